cmake_minimum_required(VERSION 3.25)
project(grace VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

option(GRACE_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(GRACE_TSAN "Build with ThreadSanitizer (scripts/test-sanitizers.sh tsan)" OFF)
# libFuzzer targets in tests/fuzz (clang only; scripts/fuzz.sh). Every library
# gets coverage instrumentation and ASan + UBSan, so a finding anywhere in the
# parsing code stops the fuzzer.
option(GRACE_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
option(GRACE_BENCHMARKS "Build the Google Benchmark binaries" ON)
option(GRACE_TESTS "Build the tests" ON)
option(GRACE_FULL_DEBUG_INFO "RelWithDebInfo with full -g instead of line tables (-g1)" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

add_compile_options(-Wall -Wextra)
if((GRACE_SANITIZE AND GRACE_TSAN) OR (GRACE_FUZZ AND GRACE_TSAN))
  message(FATAL_ERROR "GRACE_TSAN cannot be combined with GRACE_SANITIZE or GRACE_FUZZ (one sanitizer runtime per binary)")
endif()
# Sanitizer builds: -O1 and line tables only (-g1). Their cold build and their
# test run both count against CI's 60 minutes; -O1 keeps the stacks exact
# (little inlining) and -g1 is all a sanitizer report needs (file:line), at a
# fraction of -O2 -g's compile time and object size.
if(GRACE_SANITIZE OR GRACE_TSAN)
  set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O1 -g1 -DNDEBUG")
elseif(NOT GRACE_FULL_DEBUG_INFO)
  # The normal build (what the tests, the benchmarks and `grace up` run): -O2
  # with line tables only. Backtraces, perf and gdb's file:line need no more;
  # full -g (local variables and types for a debugger) made a heavy source
  # 54% slower to compile (services/gate/main.cc, user CPU: -g 25.5 s, -g1
  # 16.6 s, -g0 15.2 s), which a cold CI pays on every file.
  # -DGRACE_FULL_DEBUG_INFO=ON for -g. The images build Release and strip.
  set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O2 -g1 -DNDEBUG")
endif()
if(GRACE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  # The ASan build compiles with clang or gcc (scripts/test-sanitizers.sh
  # picks clang); only gcc defines __SANITIZE_ADDRESS__, so code that must
  # know (the tests' resident-memory bounds) keys on this.
  add_compile_definitions(GRACE_ASAN=1)
endif()
if(GRACE_TSAN)
  # -U__SANITIZE_THREAD__: Debian's libprotobuf was built without TSan, and
  # protobuf's map_field.h adds two members to MapFieldBase when that macro
  # is set, so our inlined code and the library disagreed on the layout of
  # every message with a map field (Scene, Status details): the library's
  # MapFieldBase::Destruct freed a wrong pointer in Scene::ArenaDtor, which
  # killed orchestrator_service_test under TSan (tests/sanitizer/
  # protobuf_map_abi.cc, single-threaded, crashes without this). The macro
  # only selects header code; the instrumentation does not depend on it.
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer -U__SANITIZE_THREAD__)
  add_link_options(-fsanitize=thread)
  # Since __SANITIZE_THREAD__ is gone, the project's own TSan annotations
  # (common/rpc/tsan_handover.h) key on this instead.
  add_compile_definitions(GRACE_TSAN=1)
endif()
if(GRACE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "GRACE_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++), not ${CMAKE_CXX_COMPILER_ID}")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Threads REQUIRED)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CURL REQUIRED)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(prometheus-cpp CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(xgboost CONFIG REQUIRED)
find_library(LIBSVM_LIBRARY svm REQUIRED)
find_library(LIBLINEAR_LIBRARY linear REQUIRED)
find_path(LIBSVM_INCLUDE_DIR libsvm/svm.h REQUIRED)
find_library(HIREDIS_LIBRARY hiredis REQUIRED)
find_path(HIREDIS_INCLUDE_DIR hiredis/hiredis.h REQUIRED)
find_path(HTTPLIB_INCLUDE_DIR httplib.h REQUIRED)
if(GRACE_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  include(GoogleTest)
endif()
if(GRACE_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

# Every target includes from the repository root: #include "common/core/status.h".
include_directories(${PROJECT_SOURCE_DIR})

# Where tests and tools find the real MANNERS-DB by default.
set(GRACE_MANNERSDB_DIR "${PROJECT_SOURCE_DIR}/../shared/data/mannersdb" CACHE PATH
    "Directory holding the public MANNERS-DB files")
add_compile_definitions(GRACE_VERSION="${PROJECT_VERSION}")

add_subdirectory(proto)
add_subdirectory(common)
add_subdirectory(services)
add_subdirectory(tools)
if(GRACE_TESTS)
  add_subdirectory(tests)
endif()
if(GRACE_BENCHMARKS)
  add_subdirectory(bench)
endif()
