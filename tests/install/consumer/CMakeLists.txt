# A separate project that uses an installed PAW4D through find_package(paw4d).
cmake_minimum_required(VERSION 3.20)
project(paw4d_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(paw4d 0.1 REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE paw4d::core)
