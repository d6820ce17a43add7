# Tests of paw4d::eval that also need the command sources (cmd_*.cc are not part of the library).
paw4d_add_test(eval evaluate
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/evaluate_test.cc
          ${PROJECT_SOURCE_DIR}/eval/cmd_eval.cc ${PROJECT_SOURCE_DIR}/eval/cmd_check.cc
  DEPS paw4d::eval)
# The --voxels-out test reads the .vdb files back with OpenVDB and meshes with geometry/.
paw4d_add_test(eval voxel_export SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/voxel_export_test.cc
               DEPS paw4d::eval paw4d::geometry OpenVDB::openvdb)
target_compile_definitions(eval_voxel_export_test PRIVATE PAW4D_BLENDER_EXECUTABLE="${PAW4D_BLENDER}")
set(PAW4D_CUSTOM_TESTS ${PAW4D_CUSTOM_TESTS} evaluate voxel_export PARENT_SCOPE)
