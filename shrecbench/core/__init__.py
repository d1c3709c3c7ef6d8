"""The public core of shrecbench: meshes, the shape context, parameters, protocols, plugins.

Plugins import only the names re-exported here (and the pure kernels of
:mod:`shrecbench.core.geometry`).
"""

from .backends import BACKENDS, compiled_module
from .context import (
    LAPLACIANS,
    ArrayKey,
    Eigenpairs,
    Geodesic,
    Key,
    Laplacian,
    Rings,
    ShapeContext,
    Spectrum,
    TOSCA_SQRT_AREA,
    tosca_length_unit,
)
from .diskcache import DiskCache
from .errors import DatasetError, MeshError, ParameterError, PluginError, ShrecbenchError
from .hookspecs import hookimpl
from .io import read_mesh, write_mesh
from .mesh import Mesh
from .params import Param, ParamSpec
from .protocols import (
    Correspondence,
    Descriptor,
    Detector,
    MethodOutput,
    Metric,
    ShapePair,
    TransformedShape,
    Transformation,
)
from .registry import PluginInfo, Registry, default_registry

__all__ = [
    "LAPLACIANS", "ArrayKey", "Correspondence", "DatasetError", "Descriptor", "Detector", "DiskCache", "Eigenpairs",
    "Geodesic", "Key", "Laplacian", "Mesh", "MeshError", "MethodOutput", "Metric", "Param", "ParamSpec",
    "ParameterError", "PluginError", "PluginInfo", "Registry", "Rings", "ShapeContext", "ShapePair",
    "ShrecbenchError", "Spectrum", "TransformedShape", "Transformation", "default_registry", "hookimpl",
    "read_mesh", "write_mesh", "BACKENDS", "compiled_module", "TOSCA_SQRT_AREA", "tosca_length_unit",
]
