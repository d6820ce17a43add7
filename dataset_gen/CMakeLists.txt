# paw4d::gen: procedural animals, plan, camera paths, job runner, validator, stats.
# Every dataset_gen/*.cc except main.cc and cmd_*.cc is the library; paw4d-gen is main.cc plus
# the cmd_*.cc command files (each defines one Add<Name>Command of commands.h).
file(GLOB gen_all CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
file(GLOB gen_commands CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cc)
set(gen_library ${gen_all})
list(REMOVE_ITEM gen_library ${CMAKE_CURRENT_SOURCE_DIR}/main.cc ${gen_commands})
paw4d_add_library(gen SOURCES ${gen_library} PUBLIC_DEPS paw4d::core paw4d::geometry paw4d::formats paw4d::model
                  PRIVATE_DEPS TBB::tbb opencv_imgproc)
target_compile_definitions(paw4d_gen PRIVATE PAW4D_BLENDER_SCRIPTS_DIR="${PROJECT_SOURCE_DIR}/blender_scripts"
                                             PAW4D_BLENDER_EXECUTABLE="${PAW4D_BLENDER}")
paw4d_add_executable(paw4d-gen SOURCES main.cc ${gen_commands} DEPS paw4d::gen)
