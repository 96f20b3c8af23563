find_package(HDF5 REQUIRED COMPONENTS C)

# The HDF5 files of runs and of cached beds.
add_library(nscd_storage src/storage/run_file.cpp)
add_library(nscd::storage ALIAS nscd_storage)
target_include_directories(nscd_storage PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/src>)
target_link_libraries(nscd_storage
  PUBLIC nscd::core nscd::api HDF5::HDF5
  PRIVATE granular_warnings granular_sanitizers)

# One experiment from parameters to files, shared by the CLI and the server's workers.
add_library(nscd_jobs src/jobs/experiment.cpp)
add_library(nscd::jobs ALIAS nscd_jobs)
target_link_libraries(nscd_jobs
  PUBLIC nscd::storage
  PRIVATE granular_warnings granular_sanitizers)
target_compile_definitions(nscd_jobs PRIVATE GRANULAR_VERSION="${PROJECT_VERSION}")

add_executable(granular src/cli/granular_main.cpp)
target_link_libraries(granular PRIVATE nscd::jobs granular_warnings granular_sanitizers)

add_executable(granular-demo src/cli/deposit_demo.cpp)
target_link_libraries(granular-demo PRIVATE nscd::core granular_warnings granular_sanitizers)
