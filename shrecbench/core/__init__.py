"""The public face of shrecbench's core: what a plugin author imports.

The core has three layers, imported one way only (bench -> plugin -> geometry):

- :mod:`shrecbench.core.geometry`: meshes, I/O, checks, numerical operators, the shape context;
- :mod:`shrecbench.core.plugin`: hookspecs, protocols, parameters, the registry;
- :mod:`shrecbench.core.bench`: data sets, jobs, executors, the results store, runner, reports.

Plugins import only the names re-exported here (and the pure kernels of
:mod:`shrecbench.core.geometry`), never the bench layer.
"""

from shrecbench.core.geometry.backends import BACKENDS, compiled_module
from shrecbench.core.geometry.context import (
    LAPLACIANS,
    Adjacency,
    ArrayKey,
    Eigenpairs,
    Geodesic,
    Key,
    Laplacian,
    Rings,
    ShapeContext,
    Spectrum,
    VertexTree,
    TOSCA_SQRT_AREA,
    tosca_length_unit,
)
from shrecbench.core.geometry.diskcache import DiskCache
from shrecbench.core.errors import DatasetError, MeshError, ParameterError, PluginError, ShrecbenchError
from shrecbench.core.plugin.hookspecs import hookimpl
from shrecbench.core.geometry.io import read_mesh, write_mesh
from shrecbench.core.geometry.mesh import Mesh
from shrecbench.core.plugin.params import Param, ParamSpec
from shrecbench.core.plugin.protocols import (
    Correspondence,
    Descriptor,
    Detector,
    MethodOutput,
    Metric,
    ShapePair,
    TransformedShape,
    Transformation,
)
from shrecbench.core.plugin.registration import Preset
from shrecbench.core.plugin.registry import PluginInfo, Registry, default_registry

__all__ = [
    "LAPLACIANS", "Adjacency", "ArrayKey", "Correspondence", "DatasetError", "Descriptor", "Detector", "DiskCache", "Eigenpairs",
    "Geodesic", "Key", "Laplacian", "Mesh", "MeshError", "MethodOutput", "Metric", "Param", "ParamSpec",
    "ParameterError", "PluginError", "PluginInfo", "Preset", "Registry", "Rings", "ShapeContext", "ShapePair",
    "ShrecbenchError", "Spectrum", "TransformedShape", "Transformation", "default_registry", "hookimpl",
    "read_mesh", "write_mesh", "BACKENDS", "compiled_module", "TOSCA_SQRT_AREA", "tosca_length_unit",
    "VertexTree",
]
