"""ISS keypoints and FPFH descriptors through open3d, as a shrecbench plugin package."""
