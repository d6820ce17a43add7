# interop_test checks the importers' prediction directories with the prediction format's own
# validator (paw4d::formats CheckPrediction), so the two sides of docs/formats/prediction.md
# cannot drift.
paw4d_add_test(baselines_io interop SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/interop_test.cc
               DEPS paw4d::io paw4d::formats)
set(PAW4D_CUSTOM_TESTS ${PAW4D_CUSTOM_TESTS} interop PARENT_SCOPE)
