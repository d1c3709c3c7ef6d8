"""The geometry layer: meshes, their I/O and checks, the numerical operators, the shape context.

Modules by job:

- :mod:`.mesh`, :mod:`.io`, :mod:`.validate`: the immutable :class:`~.mesh.Mesh`, reading and
  writing mesh files, mesh checks;
- :mod:`.basic`, :mod:`.laplacian`, :mod:`.spectrum`, :mod:`.geodesic`, :mod:`.rings`,
  :mod:`.neighbours`: pure numerical kernels on numpy/scipy arrays (no caching, no I/O), tested
  against closed forms and other libraries and reusable by third-party plugins;
- :mod:`.context`: the per-shape :class:`~.context.ShapeContext` and its cache keys;
- :mod:`.diskcache`, :mod:`.files`, :mod:`.backends`: the disk cache, atomic writes, the
  compiled-kernel (numba) helper.

Nothing here imports the plugin or bench layers.
"""
