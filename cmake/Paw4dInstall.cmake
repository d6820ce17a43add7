# Install the libraries, headers and commands with exported targets, so that another CMake
# project can `find_package(paw4d)` and link `paw4d::core` (or any other module).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

get_property(paw4d_libraries GLOBAL PROPERTY PAW4D_LIBRARIES)
get_property(paw4d_folders GLOBAL PROPERTY PAW4D_FOLDERS)
get_property(paw4d_executables GLOBAL PROPERTY PAW4D_EXECUTABLES)

install(TARGETS ${paw4d_libraries} EXPORT paw4dTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/paw4d)
# Headers by folder (the include path is "<folder>/<header>.h": dataset_gen/, not gen/), without
# the command declarations (commands.h), which belong to the executables only.
foreach(folder ${paw4d_folders})
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/${folder}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/paw4d/${folder}
          FILES_MATCHING PATTERN "*.h" PATTERN "commands.h" EXCLUDE)
endforeach()
if(paw4d_executables)
  install(TARGETS ${paw4d_executables} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
install(DIRECTORY ${PROJECT_SOURCE_DIR}/blender_scripts/ DESTINATION ${CMAKE_INSTALL_DATADIR}/paw4d/blender_scripts
        FILES_MATCHING PATTERN "*.py")

install(EXPORT paw4dTargets NAMESPACE paw4d:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/paw4d)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/paw4dConfig.cmake.in
    ${PROJECT_BINARY_DIR}/paw4dConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/paw4d)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/paw4dConfigVersion.cmake
    COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/paw4dConfig.cmake ${PROJECT_BINARY_DIR}/paw4dConfigVersion.cmake
              ${PROJECT_SOURCE_DIR}/cmake/Paw4dOpenVDB.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/paw4d)
