# The overlay test scores a fixture prediction with paw4d::eval before building the page.
paw4d_add_test(leaderboard overlay SOURCES overlay_test.cc DEPS paw4d::board paw4d::eval)
set(PAW4D_CUSTOM_TESTS ${PAW4D_CUSTOM_TESTS} overlay PARENT_SCOPE)
