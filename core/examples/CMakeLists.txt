# Programs that use the engine alone (nscd::core), without the API, the storage or the server.

# granular-demo: the engine's smoke run from a terminal (a small deposit, per-step figures).
add_executable(granular-demo deposit_demo.cpp)
target_link_libraries(granular-demo PRIVATE nscd::core granular_warnings granular_sanitizers)
