# interop_test checks the importers' prediction directories with the prediction format's own
# validator (paw4d::formats CheckPrediction), so the two sides of docs/formats/prediction.md
# cannot drift.
paw4d_add_test(baselines_io interop SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/interop_test.cc
               DEPS paw4d::io paw4d::formats)

# methods_test runs paw4d-import's command line (RunTool + AddImportCommands): it compiles the
# command files, which are not part of the library.
file(GLOB io_command_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/baselines_io/cmd_*.cc)
paw4d_add_test(baselines_io methods SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/methods_test.cc ${io_command_sources}
               DEPS paw4d::io)
set(PAW4D_CUSTOM_TESTS ${PAW4D_CUSTOM_TESTS} interop methods PARENT_SCOPE)
