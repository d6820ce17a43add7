# Every bench/<name>_bench.cc becomes the executable bench_<name> (Google Benchmark), linked to
# every paw4d library. Results go to docs/performance.md with the machine they ran on.
get_property(paw4d_libraries GLOBAL PROPERTY PAW4D_LIBRARIES)
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
foreach(source ${bench_sources})
  get_filename_component(file_name ${source} NAME_WE)
  string(REGEX REPLACE "_bench$" "" name ${file_name})
  add_executable(bench_${name} ${source})
  target_link_libraries(bench_${name} PRIVATE ${paw4d_libraries} benchmark::benchmark)
  target_include_directories(bench_${name} PRIVATE ${PROJECT_SOURCE_DIR})
  paw4d_target_defaults(bench_${name})
  set_target_properties(bench_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
endforeach()
