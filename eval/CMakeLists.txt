# paw4d::eval: metrics, world alignment, protocol (loading + pure scoring), results.
# Every eval/*.cc except main.cc and cmd_*.cc is the library; paw4d-eval is main.cc plus the
# cmd_*.cc command files (each defines one Add<Name>Command of commands.h).
# TBB and OpenVDB are private: nothing outside eval sees them. IoU3D counts exact per-row
# occupancy runs (OpenVDB grids, used at first, cost more than the whole exact ray path:
# docs/metrics.md); OpenVDB only writes the occupancy files of eval/voxel_export.h.
file(GLOB eval_all CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
file(GLOB eval_commands CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cc)
set(eval_library ${eval_all})
list(REMOVE_ITEM eval_library ${CMAKE_CURRENT_SOURCE_DIR}/main.cc ${eval_commands})
paw4d_add_library(eval
  SOURCES ${eval_library}
  PUBLIC_DEPS paw4d::core paw4d::geometry paw4d::formats
  PRIVATE_DEPS TBB::tbb OpenVDB::openvdb opencv_imgproc)
paw4d_add_executable(paw4d-eval SOURCES main.cc ${eval_commands} DEPS paw4d::eval)
