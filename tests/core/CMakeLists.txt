# Core tests with extra dependencies (the others are registered by tests/CMakeLists.txt).
# image_test writes EXR files with OpenEXR directly (half channels, offset data windows) to
# check what the reader does with files core's own writer never produces.
paw4d_add_test(core image SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/image_test.cc
               DEPS paw4d::core OpenEXR::OpenEXR opencv_imgcodecs)
set(PAW4D_CUSTOM_TESTS ${PAW4D_CUSTOM_TESTS} image PARENT_SCOPE)
