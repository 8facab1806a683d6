# The service binaries' link sets (serving apart from research), read from
# build.ninja: --as-needed hides them from ldd.
add_test(NAME build_link_set
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/link_set_test.py --build-dir ${PROJECT_BINARY_DIR})
set_tests_properties(build_link_set PROPERTIES TIMEOUT 60 LABELS "build")
