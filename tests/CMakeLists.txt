if(GRANULAR_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)

  # Helpers shared by the suites (tests/support/).
  add_library(granular_test_support INTERFACE)
  target_include_directories(granular_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})

  add_executable(core_tests
    core/free_fall_test.cpp
    core/rolling_test.cpp
    core/column_test.cpp
    core/collision_test.cpp
    core/detection_test.cpp
    core/contact_order_test.cpp
    core/pile_test.cpp
    core/determinism_test.cpp
    core/settings_test.cpp
    core/texture_test.cpp
    core/clusters_test.cpp
    core/tilt_test.cpp
    core/avalanche_test.cpp
    core/depth_law_test.cpp
    core/onset_test.cpp
    core/checkpoint_test.cpp
    core/vector_update_test.cpp
    core/residual_test.cpp
    core/accelerated_solver_test.cpp
    core/preparation_test.cpp
  )
  # White-box tests reach the engine's private headers (cell list, solver) too.
  target_include_directories(core_tests PRIVATE ${PROJECT_SOURCE_DIR}/core/src)
  target_link_libraries(core_tests PRIVATE nscd::core granular_test_support GTest::gtest_main
                                           granular_warnings granular_sanitizers)
  granular_unity_build(core_tests)
  gtest_discover_tests(core_tests DISCOVERY_TIMEOUT 60)

  add_executable(api_tests
    api/run_params_test.cpp
    api/run_params_fuzz_test.cpp
    api/texture_json_test.cpp
    api/csv_test.cpp
    api/cluster_json_test.cpp
    api/bed_document_test.cpp
    api/study_test.cpp
    api/parallel_run_test.cpp
    api/run_resource_test.cpp
    api/study_resource_test.cpp
  )
  target_link_libraries(api_tests PRIVATE nscd::api granular_test_support GTest::gtest_main
                                          granular_warnings granular_sanitizers)
  granular_unity_build(api_tests)
  gtest_discover_tests(api_tests DISCOVERY_TIMEOUT 60)

  add_executable(storage_tests
    server/run_file_test.cpp
    server/checkpoint_file_test.cpp
    server/bed_document_hdf5_test.cpp
  )
  target_link_libraries(storage_tests PRIVATE nscd::jobs granular_test_support GTest::gtest_main
                                              granular_warnings granular_sanitizers)
  granular_unity_build(storage_tests)
  gtest_discover_tests(storage_tests DISCOVERY_TIMEOUT 60)
endif()

if(GRANULAR_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(solver_bench bench/solver_bench.cpp)
  target_include_directories(solver_bench PRIVATE ${PROJECT_SOURCE_DIR}/core/src)
  target_link_libraries(solver_bench PRIVATE nscd::core benchmark::benchmark granular_warnings)
  add_executable(solver_states bench/solver_states.cpp)
  target_link_libraries(solver_states PRIVATE nscd::core granular_warnings)
endif()

# granular-server (issue 4): in-process API tests on an ephemeral port, the run store, and the
# real binary driven by curl (tests/integration/*.sh). Names start with "server." and
# "integration." so that `ctest -R 'server|integration'` picks them.
if(GRANULAR_BUILD_TESTS)
  add_executable(server_tests
    server/server_test.cpp
    server/run_store_test.cpp
    server/response_cache_test.cpp
    server/slurm_executor_test.cpp
    server/compression_test.cpp
    server/bed_fixture.cpp
  )
  find_package(ZLIB REQUIRED)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(BROTLIDEC REQUIRED IMPORTED_TARGET libbrotlidec)
  target_link_libraries(server_tests PRIVATE nscd::server PkgConfig::CPPHTTPLIB PkgConfig::BROTLIDEC
                                             ZLIB::ZLIB granular_test_support GTest::gtest_main
                                             granular_warnings granular_sanitizers)
  target_compile_definitions(server_tests PRIVATE
    GRANULAR_OPENAPI_PATH="${PROJECT_SOURCE_DIR}/api/openapi.yaml")
  granular_unity_build(server_tests)
  # Alone for httplib.h's `_res` macro (server/CMakeLists.txt).
  set_source_files_properties(server/server_test.cpp server/bed_fixture.cpp
                              PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
  gtest_discover_tests(server_tests TEST_PREFIX "server." DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT 300)

  file(GLOB granular_integration_scripts CONFIGURE_DEPENDS
       ${CMAKE_CURRENT_SOURCE_DIR}/integration/*.sh)
  foreach(script IN LISTS granular_integration_scripts)
    get_filename_component(name ${script} NAME_WE)
    add_test(NAME integration.${name}
             COMMAND bash ${script} $<TARGET_FILE:granular-server>)
    set_tests_properties(integration.${name} PROPERTIES TIMEOUT 600)
  endforeach()
endif()

# End-to-end test of the web page (web/) against granular-server, in headless Chromium
# (Debian's /usr/bin/chromium, driven by playwright-core from tests/e2e/package-lock.json; the
# test runs `npm ci` itself when tests/e2e/node_modules is missing). Exit code 77 = skipped
# (no Chromium; scripts/setup.sh installs it).
if(GRANULAR_BUILD_TESTS AND TARGET granular-server)
  find_program(GRANULAR_NODE_EXECUTABLE node)
  if(GRANULAR_NODE_EXECUTABLE)
    add_test(NAME web_e2e
      COMMAND ${GRANULAR_NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/e2e/page.test.mjs
              --server $<TARGET_FILE:granular-server> --web ${PROJECT_SOURCE_DIR}/web
      WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/e2e)
    set_tests_properties(web_e2e PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE 77 LABELS e2e)
  else()
    message(STATUS "node not found: the web_e2e test is not registered")
  endif()
endif()

# The reliability suites of docs/reliability.md (tests/reliability/*.py, standard-library
# Python against the real binary), in their short versions; tests/reliability/run.sh runs the
# full ones. Exit code 77 = skipped (disk_full without the right to mount a tmpfs).
if(GRANULAR_BUILD_TESTS AND TARGET granular-server)
  find_program(GRANULAR_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
  find_program(GRANULAR_PYTHON3 NAMES python3)
  # Under the sanitizers the server is three to four times slower and its throughput means
  # nothing: one kill of each kind (and of each checkpoint moment) and a shorter load there,
  # for CI's time; the same checks.
  if(GRANULAR_SANITIZE)
    set(granular_crash_args "crash\;--kills\;5\;--checkpoint-kills\;2")
    set(granular_load_args "load\;--seconds\;2\;--wrk-seconds\;1")
  else()
    set(granular_crash_args "crash\;--kills\;8\;--checkpoint-kills\;3")
    set(granular_load_args "load\;--seconds\;5\;--wrk-seconds\;2")
  endif()
  set(granular_reliability_suites
      "bad_input\;--count\;3000"
      "${granular_crash_args}"
      "disk_full"
      "${granular_load_args}"
      "determinism"
      "access"
      "operations\;--kills\;12")
  foreach(suite IN LISTS granular_reliability_suites)
    list(POP_FRONT suite name)
    add_test(NAME reliability.${name}
             COMMAND ${GRANULAR_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/reliability/${name}.py
                     --server $<TARGET_FILE:granular-server> ${suite})
    set_tests_properties(reliability.${name} PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE 77
                                                        LABELS reliability)
  endforeach()
endif()

# The Slurm harness (tests/slurm/cluster.sh: a real one-node cluster that a test starts in a
# temporary directory of its own, for the server's Slurm executor) and what it shows of Slurm.
# Exit code 77 = skipped (Slurm not installed; scripts/setup.sh installs it).
if(GRANULAR_BUILD_TESTS)
  add_test(NAME slurm.cluster_smoke
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/cluster_smoke_test.sh)
  set_tests_properties(slurm.cluster_smoke PROPERTIES TIMEOUT 180 SKIP_RETURN_CODE 77
                                                      LABELS slurm)
  # granular-server --executor slurm on that cluster: a study, a kill -9, the restart.
  add_test(NAME slurm.executor
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/executor_test.sh
                   $<TARGET_FILE:granular-server> $<TARGET_FILE:granular>)
  set_tests_properties(slurm.executor PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77 LABELS slurm)
endif()

# The container image (docker/Dockerfile) built and run with podman (tests/container), and the
# Python examples (examples/) against the real server: release pass only (CMakePresets.json).
if(GRANULAR_BUILD_TESTS AND TARGET granular-server)
  add_subdirectory(container)
  add_subdirectory(examples)
endif()

# clang-tidy over every translation unit of this build (scripts/tidy.sh, .clang-tidy), in the
# release pass only: the sanitizer build's sources and flags are the same. Second in COST to
# the image's build, so that ctest -j starts it early and the short tests run beside it.
find_program(GRANULAR_CLANG_TIDY clang-tidy)
if(GRANULAR_BUILD_TESTS AND NOT GRANULAR_SANITIZE AND GRANULAR_CLANG_TIDY)
  add_test(NAME static.clang_tidy
           COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/tidy.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(static.clang_tidy PROPERTIES LABELS static TIMEOUT 1200 COST 5000)
elseif(GRANULAR_BUILD_TESTS AND NOT GRANULAR_SANITIZE)
  message(STATUS "clang-tidy not found: the static.clang_tidy test is not registered")
endif()
