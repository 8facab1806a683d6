# Unit tests mirror the source tree; integration/ runs real processes.
# grace_add_test(name SOURCES ... LIBS ...) builds one GoogleTest binary and
# registers each test with ctest. Tests find the real data through
# GRACE_MANNERSDB_DIR and skip with a message when it is absent. Each test
# is labelled with its binary's name, so a suite can pick binaries
# (scripts/test-sanitizers.sh: `ctest -L '^(rpc_test|...)$'`).
function(grace_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main GTest::gmock)
  target_compile_definitions(${name} PRIVATE
    GRACE_MANNERSDB_DIR="${GRACE_MANNERSDB_DIR}"
    GRACE_BINARY_DIR="${PROJECT_BINARY_DIR}"
    GRACE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 LABELS ${name})
endfunction()

grace_add_test(core_test SOURCES common/core/schema_test.cc common/core/explanation_test.cc
               common/core/slot_scores_test.cc common/core/slot_scores_property_test.cc
               common/core/utf8_test.cc LIBS grace_core)

add_subdirectory(common/security)
add_subdirectory(common/data)
add_subdirectory(common/ml)
add_subdirectory(common/eval)
add_subdirectory(common/store)
add_subdirectory(common/llm)
add_subdirectory(common/memory)
add_subdirectory(common/api)
add_subdirectory(common/rpc)
add_subdirectory(services/gate)
add_subdirectory(services/llm)
add_subdirectory(services/autoencoder)
add_subdirectory(services/orchestrator)
add_subdirectory(tools/grace/client)
add_subdirectory(integration)
add_subdirectory(deploy)
# Corpus replay of the fuzz targets (every build), the libFuzzer binaries
# (GRACE_FUZZ), and the sanitizer canaries (GRACE_SANITIZE / GRACE_TSAN).
add_subdirectory(fuzz)
add_subdirectory(sanitizer)
# What each binary links, read from the generated build files.
add_subdirectory(build)
