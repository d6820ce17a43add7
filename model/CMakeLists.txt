# paw4d::model: SMAL-format articulated model, LBS and its derivatives, the built-in procedural
# quadruped (its body is a geometry/ SDF union meshed by geometry/meshing).
paw4d_add_library(model
  SOURCES model.cc lbs.cc quadruped.cc params_io.cc joint_map.cc
  PUBLIC_DEPS paw4d::core
  PRIVATE_DEPS paw4d::geometry)
