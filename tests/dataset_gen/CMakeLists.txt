# Tests of paw4d::gen that also need command sources (cmd_*.cc are not part of the library).
paw4d_add_test(dataset_gen animals
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/animals_test.cc
          ${PROJECT_SOURCE_DIR}/dataset_gen/cmd_model.cc ${PROJECT_SOURCE_DIR}/dataset_gen/cmd_animals.cc
  DEPS paw4d::gen)
set(PAW4D_CUSTOM_TESTS ${PAW4D_CUSTOM_TESTS} animals PARENT_SCOPE)
paw4d_add_test(dataset_gen model_pose
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/model_pose_test.cc ${PROJECT_SOURCE_DIR}/dataset_gen/cmd_model.cc
  DEPS paw4d::gen)

# Generator (plan/render/validate) tests: the Blender integration test carries the "blender"
# label and skips itself when Blender cannot be run.
paw4d_add_test(dataset_gen render SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/render_test.cc DEPS paw4d::gen LABELS blender
               TIMEOUT 900)
target_compile_definitions(dataset_gen_render_test PRIVATE PAW4D_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set(PAW4D_CUSTOM_TESTS ${PAW4D_CUSTOM_TESTS} animals model_pose render PARENT_SCOPE)
