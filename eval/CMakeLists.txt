# paw4d::eval: metrics, alignment, protocol, results, and the paw4d-eval command.
# TBB is private: nothing outside eval sees it. (IoU3D counts exact per-row occupancy runs;
# OpenVDB grids, used at first, cost more than the whole exact ray path: docs/metrics.md.)
paw4d_add_library(eval
  SOURCES chamfer.cc iou3d.cc alignment.cc image_metrics.cc evaluate.cc
  PUBLIC_DEPS paw4d::core paw4d::geometry paw4d::formats
  PRIVATE_DEPS TBB::tbb opencv_imgproc)
paw4d_add_executable(paw4d-eval SOURCES main.cc DEPS paw4d::eval)
