# paw4d::model: SMAL-format articulated model, LBS and its derivatives, implicit-surface meshing,
# the built-in procedural quadruped. Depends on paw4d::core only.
paw4d_add_library(model
  SOURCES model.cc lbs.cc implicit.cc quadruped.cc params_io.cc
  PUBLIC_DEPS paw4d::core)
