# Fuzz targets of every reader the toolkit owns (docs/reliability.md).
#   fuzz/<name>_fuzz.cc     defines LLVMFuzzerTestOneInput for one reader
#   fuzz/corpus/<name>/     seed inputs and every finding's regression input (kept for good)
#   fuzz/dict/<name>.dict   libFuzzer dictionary of the format's tokens
# PAW4D_FUZZ=ON (clang): fuzz_<name> libFuzzer binaries (`make fuzz`, scripts/run-fuzzers.sh).
# Otherwise, with the tests: fuzz_<name>_regress runs the target on its corpus as the CTest
# test "fuzz/<name>_corpus", with the normal compiler and no libFuzzer.

# paw4d_add_fuzz_target(<name> DEPS <libraries>)
function(paw4d_add_fuzz_target name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  set(source ${CMAKE_CURRENT_SOURCE_DIR}/${name}_fuzz.cc)
  set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  if(PAW4D_FUZZ)
    set(target fuzz_${name})
    add_executable(${target} ${source})
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
    add_dependencies(paw4d_fuzzers ${target})
  elseif(PAW4D_BUILD_TESTS)
    set(target fuzz_${name}_regress)
    add_executable(${target} ${source} ${CMAKE_CURRENT_SOURCE_DIR}/regress_main.cc)
    add_test(NAME fuzz/${name}_corpus COMMAND ${target} ${corpus})
    set_tests_properties(fuzz/${name}_corpus PROPERTIES TIMEOUT 300 LABELS fuzz)
  else()
    return()
  endif()
  target_link_libraries(${target} PRIVATE ${ARG_DEPS})
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR})
  paw4d_target_defaults(${target})
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  set_property(GLOBAL APPEND PROPERTY PAW4D_FUZZ_TARGETS ${name})
endfunction()

if(PAW4D_FUZZ)
  add_custom_target(paw4d_fuzzers)
endif()

# core readers
paw4d_add_fuzz_target(anime DEPS paw4d::core)
paw4d_add_fuzz_target(mesh_ply DEPS paw4d::core)
paw4d_add_fuzz_target(mesh_obj DEPS paw4d::core)
paw4d_add_fuzz_target(mesh_off DEPS paw4d::core)
paw4d_add_fuzz_target(npy DEPS paw4d::core)
paw4d_add_fuzz_target(npz DEPS paw4d::core)
paw4d_add_fuzz_target(png DEPS paw4d::core)
paw4d_add_fuzz_target(exr DEPS paw4d::core)
paw4d_add_fuzz_target(cameras_json DEPS paw4d::core)
# model, evaluator, generator, importers, leaderboard, reconstruction readers
paw4d_add_fuzz_target(model_npz DEPS paw4d::model)
paw4d_add_fuzz_target(dataset_manifest DEPS paw4d::formats paw4d::io)
paw4d_add_fuzz_target(prediction_manifest DEPS paw4d::formats)
paw4d_add_fuzz_target(plan_json DEPS paw4d::gen)
paw4d_add_fuzz_target(results_json DEPS paw4d::board)
paw4d_add_fuzz_target(coco_rle DEPS paw4d::io)
paw4d_add_fuzz_target(animer_npz DEPS paw4d::io)
paw4d_add_fuzz_target(megasam_npz DEPS paw4d::io)
paw4d_add_fuzz_target(genzoo_npz DEPS paw4d::io)
paw4d_add_fuzz_target(shape_npz DEPS paw4d::recon)
