find_package(HDF5 REQUIRED COMPONENTS C)

# The HDF5 files of runs and of cached beds.
add_library(nscd_storage
  src/storage/hdf5_io.cpp
  src/storage/partial_files.cpp
  src/storage/uploaded_beds.cpp
  src/storage/run_file.cpp
  src/storage/bed_file.cpp
  src/storage/bed_document_hdf5.cpp
  src/storage/checkpoint_file.cpp
  src/storage/xdmf.cpp)
add_library(nscd::storage ALIAS nscd_storage)
target_include_directories(nscd_storage PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/src>)
target_link_libraries(nscd_storage
  PUBLIC nscd::core nscd::api HDF5::HDF5
  PRIVATE granular_warnings granular_sanitizers)
granular_unity_build(nscd_storage)

# One experiment from parameters to files, shared by the CLI and the server's workers.
add_library(nscd_jobs src/jobs/experiment.cpp)
add_library(nscd::jobs ALIAS nscd_jobs)
target_link_libraries(nscd_jobs
  PUBLIC nscd::storage
  PRIVATE granular_warnings granular_sanitizers)

add_executable(granular src/cli/granular_main.cpp src/cli/analyse_command.cpp)
target_link_libraries(granular PRIVATE nscd::jobs granular_warnings granular_sanitizers)
granular_unity_build(granular)

# The service (granular-server): everything but main() in a library that the tests link.
# Debian's cpp-httplib is a compiled library built with OpenSSL, zlib and brotli support; its
# pkg-config file carries the matching CPPHTTPLIB_*_SUPPORT definitions, which every user of
# httplib.h must share (they change the layout of httplib's classes). Only
# src/http/http_server.cpp, src/http/connection_loop.cpp and the HTTP tests include httplib.h.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CPPHTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
find_package(SQLite3 REQUIRED)
# GET /metrics: Debian's prometheus-cpp, its core only (the registry and the text format; the
# HTTP layer serves it).
find_package(prometheus-cpp CONFIG REQUIRED)
# The compressed answers (src/http/compression.cpp): zlib's gzip and brotli's encoder, the
# libraries Debian's httplib is itself built with.
find_package(ZLIB REQUIRED)
pkg_check_modules(BROTLIENC REQUIRED IMPORTED_TARGET libbrotlienc)

add_library(nscd_server_lib
  src/app/api_routes.cpp
  src/app/auth.cpp
  src/app/metrics.cpp
  src/app/retention.cpp
  src/app/backup.cpp
  src/app/maintenance.cpp
  src/app/bed_routes.cpp
  src/app/resource_ids.cpp
  src/app/run_routes.cpp
  src/app/texture_cache.cpp
  src/app/response_cache.cpp
  src/app/study_routes.cpp
  src/app/cluster_routes.cpp
  src/app/application.cpp
  src/app/route_helpers.cpp
  src/http/compression.cpp
  src/http/connection_loop.cpp
  src/http/http_server.cpp
  src/jobs/worker_pool.cpp
  src/jobs/command.cpp
  src/jobs/slurm_executor.cpp
  src/storage/run_store.cpp
  src/storage/study_store.cpp)
add_library(nscd::server ALIAS nscd_server_lib)
# GCC 12 reports a false -Wmaybe-uninitialized inside <regex> (std::function in its NFA) when
# optimising with the sanitizers; the route patterns are std::regex, like httplib's own.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(src/http/http_server.cpp PROPERTIES
    COMPILE_OPTIONS -Wno-maybe-uninitialized)
endif()
# httplib.h includes <resolv.h>, whose `_res` macro breaks the Eigen headers that a unity batch
# may parse after it: the files that include httplib.h compile alone.
set_source_files_properties(src/http/http_server.cpp src/http/connection_loop.cpp
                            PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
target_include_directories(nscd_server_lib PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/src>)
target_link_libraries(nscd_server_lib
  PUBLIC nscd::jobs SQLite::SQLite3 Threads::Threads
  PRIVATE PkgConfig::CPPHTTPLIB PkgConfig::BROTLIENC ZLIB::ZLIB prometheus-cpp::core
          granular_warnings granular_sanitizers)
granular_unity_build(nscd_server_lib)

add_executable(granular-server src/main.cpp)
target_link_libraries(granular-server PRIVATE nscd::server granular_warnings granular_sanitizers)
