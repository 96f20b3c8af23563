add_executable(granular-demo deposit_demo.cpp)
target_link_libraries(granular-demo PRIVATE nscd::core granular_warnings granular_sanitizers)
