# Imports OpenVDB as OpenVDB::openvdb. Debian's FindOpenVDB.cmake hard-requires the Boost
# iostreams CMake package even though only libopenvdb.so needs it at run time, so the library is
# imported directly: header + shared library + TBB. Also installed with paw4dConfig.cmake, so
# that static paw4d libraries that link OpenVDB privately resolve in consumer projects.
find_path(PAW4D_OPENVDB_INCLUDE_DIR openvdb/openvdb.h)
find_library(PAW4D_OPENVDB_LIBRARY openvdb)
if(NOT PAW4D_OPENVDB_INCLUDE_DIR OR NOT PAW4D_OPENVDB_LIBRARY)
  message(FATAL_ERROR "OpenVDB not found (install libopenvdb-dev: scripts/install-deps.sh)")
endif()
if(NOT TARGET OpenVDB::openvdb)
  add_library(OpenVDB::openvdb UNKNOWN IMPORTED)
  set_target_properties(OpenVDB::openvdb PROPERTIES
      IMPORTED_LOCATION ${PAW4D_OPENVDB_LIBRARY}
      INTERFACE_INCLUDE_DIRECTORIES ${PAW4D_OPENVDB_INCLUDE_DIR}
      INTERFACE_LINK_LIBRARIES TBB::tbb)
endif()
