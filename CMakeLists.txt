cmake_minimum_required(VERSION 3.25)
project(granular_texture VERSION 0.1.0 LANGUAGES C CXX)

option(GRANULAR_BUILD_TESTS "Build the GoogleTest suites" ON)
option(GRANULAR_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(GRANULAR_UNITY_BUILD "Build api/, server/ and the tests as unity translation units" ON)
option(GRANULAR_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Flags live on INTERFACE targets that each library links PRIVATE-ly, never globally.
add_library(granular_warnings INTERFACE)
target_compile_options(granular_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Werror)
target_compile_features(granular_warnings INTERFACE cxx_std_20)

add_library(granular_sanitizers INTERFACE)
if(GRANULAR_SANITIZE)
  target_compile_options(granular_sanitizers INTERFACE
    -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(granular_sanitizers INTERFACE -fsanitize=address,undefined)
endif()

# The API, the server and the tests build as unity translation units of a few files each: their
# files instantiate the same nlohmann/json and GoogleTest templates, and compiling those once
# per batch instead of once per file halves a fresh build. The engine (core/) is left out: its
# files are few and its optimiser's view of each stays the one its benchmarks measured.
set(granular_unity_batch 6)
function(granular_unity_build target)
  if(NOT GRANULAR_UNITY_BUILD)
    return()
  endif()
  set_target_properties(${target} PROPERTIES UNITY_BUILD ON
                                             UNITY_BUILD_BATCH_SIZE ${granular_unity_batch})
endfunction()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)

add_subdirectory(core)
add_subdirectory(core/examples)
add_subdirectory(api)
add_subdirectory(server)

if(GRANULAR_BUILD_TESTS OR GRANULAR_BUILD_BENCHMARKS)
  enable_testing()
  add_subdirectory(tests)
endif()
