# Tests of paw4d::recon that need another library: the reconstruction on simulated priors
# (paw4d::gen writes them).
paw4d_add_test(reconstruct prior_world SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/prior_world_test.cc
               DEPS paw4d::recon paw4d::gen)
# The joint map against the built-in animals' rigs (paw4d::gen builds them).
paw4d_add_test(reconstruct joint_map SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/joint_map_test.cc
               DEPS paw4d::recon paw4d::gen)
set(PAW4D_CUSTOM_TESTS ${PAW4D_CUSTOM_TESTS} prior_world joint_map PARENT_SCOPE)
