# Core tests with extra dependencies or labels (the others are registered by tests/CMakeLists.txt).
# image_test writes EXR files with OpenEXR directly (half channels, offset data windows) to
# check what the reader does with files core's own writer never produces.
paw4d_add_test(core image SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/image_test.cc
               DEPS paw4d::core OpenEXR::OpenEXR opencv_imgcodecs)
# exr_blender_test renders a real Blender multilayer EXR (skipped without Blender).
paw4d_add_test(core exr_blender SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/exr_blender_test.cc
               DEPS paw4d::core LABELS blender TIMEOUT 300)
set(PAW4D_CUSTOM_TESTS ${PAW4D_CUSTOM_TESTS} image exr_blender PARENT_SCOPE)
