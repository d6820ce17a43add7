# paw4d::io: importers of other methods' outputs (prediction directories) and of external priors
# (priors directories). Every baselines_io/*.cc except main.cc and cmd_*.cc is the library;
# paw4d-import is main.cc plus the cmd_*.cc command files (each defines one Add<Name>Commands of
# commands.h). Private: paw4d::formats (the prediction manifest reader and writer).
file(GLOB io_all CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
file(GLOB io_commands CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cc)
set(io_library ${io_all})
list(REMOVE_ITEM io_library ${CMAKE_CURRENT_SOURCE_DIR}/main.cc ${io_commands})
paw4d_add_library(io
  SOURCES ${io_library}
  PUBLIC_DEPS paw4d::core paw4d::model
  PRIVATE_DEPS paw4d::formats opencv_imgproc opencv_imgcodecs opencv_videoio opencv_calib3d)
paw4d_add_executable(paw4d-import SOURCES main.cc ${io_commands} DEPS paw4d::io)
