# paw4d::geometry: point grids and kd-tree, similarity transforms and Umeyama, ICP, winding
# numbers, surface sampling. Depends on paw4d::core only; TBB is private (parallel queries).
paw4d_add_library(geometry
  SOURCES kdtree.cc similarity.cc icp.cc winding.cc sampling.cc
  PUBLIC_DEPS paw4d::core
  PRIVATE_DEPS TBB::tbb)
