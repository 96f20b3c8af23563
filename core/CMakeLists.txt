add_library(nscd_core
  src/settings.cpp
  src/world.cpp
  src/free_surface.cpp
  src/collision/cell_list.cpp
  src/collision/narrow.cpp
  src/contact/contact_set.cpp
  src/solver/batch_sweep.cpp
  src/solver/gauss_seidel.cpp
  src/solver/worker_team.cpp
  src/experiment/bed.cpp
  src/experiment/bed_fabric.cpp
  src/experiment/deposit.cpp
  src/experiment/lattice_drop.cpp
  src/experiment/rain.cpp
  src/experiment/onset.cpp
  src/experiment/avalanche.cpp
  src/experiment/tilt.cpp
  src/analysis/texture.cpp
  src/analysis/texture_validation.cpp
  src/analysis/depth_normalisation.cpp
  src/analysis/texture_statistics.cpp
  src/analysis/clusters.cpp
  src/analysis/bed_fabric.cpp
  src/analysis/depth_law.cpp
)
add_library(nscd::core ALIAS nscd_core)
target_include_directories(nscd_core
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(nscd_core
  PUBLIC Eigen3::Eigen
  PRIVATE Threads::Threads
  PRIVATE granular_warnings granular_sanitizers)
target_compile_features(nscd_core PUBLIC cxx_std_20)
