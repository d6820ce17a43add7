# paw4d::model: SMAL-format articulated model, LBS and its derivatives, the built-in procedural
# quadruped (its body is a geometry/ SDF union meshed by geometry/meshing), and the learned joint
# regressor of the built-in quadruped (model/data/quadruped_joint_regressor.json, compiled in:
# every tool has it, installed or not; a changed file re-runs CMake).
set(builtin_regressor_json ${CMAKE_CURRENT_SOURCE_DIR}/data/quadruped_joint_regressor.json)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${builtin_regressor_json})
file(READ ${builtin_regressor_json} PAW4D_BUILTIN_JOINT_REGRESSOR_JSON)
configure_file(builtin_joint_regressor.cc.in ${CMAKE_CURRENT_BINARY_DIR}/builtin_joint_regressor.cc @ONLY)
paw4d_add_library(model
  SOURCES model.cc lbs.cc quadruped.cc params_io.cc joint_map.cc joint_regressor.cc
          ${CMAKE_CURRENT_BINARY_DIR}/builtin_joint_regressor.cc
  PUBLIC_DEPS paw4d::core
  PRIVATE_DEPS paw4d::geometry)
