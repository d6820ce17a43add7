# paw4d::geometry: point grids and kd-tree, similarity transforms and Umeyama, ICP, winding
# numbers, surface sampling; implicit modelling (SDF primitives, OpenVDB level-set meshing, CGAL
# simplification) and CGAL mesh checks. Depends on paw4d::core only; TBB, OpenVDB and CGAL are
# private.
paw4d_add_library(geometry
  SOURCES kdtree.cc closest_point.cc similarity.cc icp.cc winding.cc sampling.cc sdf.cc meshing.cc mesh_checks.cc
  PUBLIC_DEPS paw4d::core
  PRIVATE_DEPS TBB::tbb OpenVDB::openvdb CGAL::CGAL)
