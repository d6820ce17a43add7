# Tests of paw4d::gen that also need command sources (cmd_*.cc are not part of the library).
paw4d_add_test(dataset_gen animals
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/animals_test.cc
          ${PROJECT_SOURCE_DIR}/dataset_gen/cmd_model.cc ${PROJECT_SOURCE_DIR}/dataset_gen/cmd_animals.cc
  DEPS paw4d::gen)
set(PAW4D_CUSTOM_TESTS ${PAW4D_CUSTOM_TESTS} animals PARENT_SCOPE)
