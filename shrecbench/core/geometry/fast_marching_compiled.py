"""numba-compiled fast-marching kernels (:func:`.fast_marching.split_obtuse_corners`,
:func:`.fast_marching.update_table`, :func:`.fast_marching.propagate_from_every_vertex`,
:func:`.fast_marching.mutual_distances`).

Imported only through :func:`~shrecbench.core.geometry.backends.compiled_module` when the kernel
first runs, so ``import shrecbench`` never imports numba. The plain-Python function is compiled
as it is (and cached on disk), so the fallback and this module give the same numbers.
"""

from __future__ import annotations

import numba

from shrecbench.core.geometry import fast_marching

propagate_from_every_vertex = numba.njit(cache=True, nogil=True)(fast_marching.propagate_from_every_vertex)
split_obtuse_corners = numba.njit(cache=True, nogil=True)(fast_marching.split_obtuse_corners)
update_table = numba.njit(cache=True, nogil=True)(fast_marching.update_table)
mutual_distances = numba.njit(cache=True, nogil=True)(fast_marching.mutual_distances)
