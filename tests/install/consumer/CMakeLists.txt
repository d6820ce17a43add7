# A separate project that uses an installed PAW4D through find_package(paw4d).
cmake_minimum_required(VERSION 3.20)
project(paw4d_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(paw4d 0.1 REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE paw4d::core)

# PAW4D_ALL_HEADERS: a generated .cc that includes every installed header; it must compile with
# the include path and dependencies the exported targets carry, and link with all of them.
if(PAW4D_ALL_HEADERS)
  add_executable(all_headers ${PAW4D_ALL_HEADERS})
  target_link_libraries(all_headers PRIVATE paw4d::core paw4d::geometry paw4d::formats paw4d::model paw4d::eval
                                            paw4d::gen paw4d::io paw4d::recon paw4d::board)
endif()
