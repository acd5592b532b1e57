# Google Benchmark binaries. Each prints what it compares; run them through tools/bench.sh.
# pcl_io: PCL's loaders are the reference the scan I/O benchmark measures against.
add_executable(bench_scan_io scan_io_bench.cpp)
target_link_libraries(bench_scan_io PRIVATE stevedore_vision pcl_io benchmark::benchmark)
stevedore_set_warnings(bench_scan_io)
