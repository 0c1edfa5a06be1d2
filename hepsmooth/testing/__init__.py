"""What hepsmooth's tests check it with, public so that benchmarks and users' tests can too.

* :mod:`~hepsmooth.testing.reference`: plain-NumPy versions of every element kernel,
  written independently of them (different formulations), float64.
* :mod:`~hepsmooth.testing.reference_mesh`: the same for one mesh-smoothing pass.
* :mod:`~hepsmooth.testing.vtk_oracle`: VTK/Verdict's tet ``shape`` (= the mean ratio)
  as an independent oracle.
* :mod:`~hepsmooth.testing.reference_polygons`: the polygon mean ratio and the GETMe
  polygon transformation (issue 28, docs/spec.md §4.12), plain NumPy, the polygon
  kernels' oracle.
* :mod:`~hepsmooth.testing.samples`: seeded element batches and meshes.
* :mod:`~hepsmooth.testing.gmsh_meshes`: external meshes of every fixed-node cell type,
  made and written (``.msh``) by gmsh, read back with ``hepsmooth.read`` (needs gmsh).

Importing this package imports neither numba nor VTK.
"""
