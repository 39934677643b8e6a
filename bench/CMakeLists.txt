find_package(benchmark REQUIRED)
add_executable(bench_sim bench_sim.cpp)
target_link_libraries(bench_sim PRIVATE ncs::launch ncs::warnings benchmark::benchmark fmt::fmt)
target_compile_definitions(bench_sim PRIVATE NCS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Whole-process `ncs sim`, with and without timeseries.csv, against that loop (issue 14).
add_executable(bench_sim_output bench_sim_output.cpp)
target_link_libraries(bench_sim_output PRIVATE ncs::launch ncs::warnings CLI11::CLI11 fmt::fmt)
add_dependencies(bench_sim_output ncs)

# Whole-loop latency (not Google Benchmark: one long real-time run).
add_executable(bench_latency bench_latency.cpp)
target_link_libraries(bench_latency PRIVATE ncs::launch ncs::links ncs::warnings CLI11::CLI11 fmt::fmt)
target_compile_definitions(bench_latency PRIVATE NCS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(bench_latency ncs ncs-plant ncs-estimator ncs-controller)
add_executable(bench_dds bench_dds.cpp)  # DDS hop latency beside ddsperf and LCM (issue 6)
target_link_libraries(bench_dds PRIVATE ncs::launch ncs::dds ncs::links ncs::warnings CLI11::CLI11 fmt::fmt)
# ncs run against a raw C liblcm three-process chain and cyclictest (issue 14, item 4).
add_executable(bench_raw_chain bench_raw_chain.cpp)
target_link_libraries(bench_raw_chain PRIVATE ncs::launch ncs::links ncs::warnings CLI11::CLI11 fmt::fmt
                                              PkgConfig::LCM)
target_compile_definitions(bench_raw_chain PRIVATE NCS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(bench_raw_chain ncs ncs-plant ncs-estimator ncs-controller)
