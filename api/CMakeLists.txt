find_package(nlohmann_json 3.10 REQUIRED)

add_library(nscd_api
  src/run_params.cpp
  src/texture_json.cpp
  src/csv.cpp
  src/cluster_json.cpp
  src/avalanche_json.cpp
  src/errors.cpp
  src/bed_document.cpp
  src/study.cpp
  src/run_resource.cpp
  src/study_resource.cpp
  src/version.cpp
)
add_library(nscd::api ALIAS nscd_api)
target_include_directories(nscd_api PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(nscd_api
  PUBLIC nscd::core nlohmann_json::nlohmann_json
  PRIVATE granular_warnings granular_sanitizers)
target_compile_definitions(nscd_api PRIVATE GRANULAR_VERSION="${PROJECT_VERSION}")
granular_unity_build(nscd_api)
