if(GRANULAR_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)

  add_executable(core_tests
    core/free_fall_test.cpp
    core/rolling_test.cpp
    core/column_test.cpp
    core/collision_test.cpp
    core/detection_test.cpp
    core/pile_test.cpp
    core/determinism_test.cpp
    core/settings_test.cpp
    core/texture_test.cpp
    core/tilt_test.cpp
  )
  # White-box tests reach the engine's private headers (cell list, solver) too.
  target_include_directories(core_tests PRIVATE ${PROJECT_SOURCE_DIR}/core/src)
  target_link_libraries(core_tests PRIVATE nscd::core GTest::gtest_main granular_warnings
                                           granular_sanitizers)
  gtest_discover_tests(core_tests DISCOVERY_TIMEOUT 60)

  add_executable(api_tests
    api/run_params_test.cpp
    api/texture_json_test.cpp
  )
  target_link_libraries(api_tests PRIVATE nscd::api GTest::gtest_main granular_warnings
                                          granular_sanitizers)
  gtest_discover_tests(api_tests DISCOVERY_TIMEOUT 60)

  add_executable(storage_tests
    server/run_file_test.cpp
  )
  target_link_libraries(storage_tests PRIVATE nscd::jobs GTest::gtest_main granular_warnings
                                              granular_sanitizers)
  gtest_discover_tests(storage_tests DISCOVERY_TIMEOUT 60)
endif()

if(GRANULAR_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(solver_bench bench/solver_bench.cpp)
  target_include_directories(solver_bench PRIVATE ${PROJECT_SOURCE_DIR}/core/src)
  target_link_libraries(solver_bench PRIVATE nscd::core benchmark::benchmark granular_warnings)
endif()
