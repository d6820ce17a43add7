# paw4d_cli: the command-line framework of the five tools (RunTool, AddListOption, the error
# reporting of a command), on CLI11. Linked only into the executables and the tests; it is not a
# library of the installed package, so no installed header (and no find_package(paw4d) consumer)
# depends on CLI11.
add_library(paw4d_cli STATIC cli.cc)
target_link_libraries(paw4d_cli PUBLIC paw4d::core CLI11::CLI11)
target_include_directories(paw4d_cli PUBLIC ${PROJECT_SOURCE_DIR})
paw4d_target_defaults(paw4d_cli)
