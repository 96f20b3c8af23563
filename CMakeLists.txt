cmake_minimum_required(VERSION 3.25)
project(granular_texture VERSION 0.1.0 LANGUAGES C CXX)

option(GRANULAR_BUILD_TESTS "Build the GoogleTest suites" ON)
option(GRANULAR_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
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
