# What every program that detects scans shares at process level: the malloc policy.
add_library(stevedore_scan_heap STATIC scan_heap.cpp)
target_include_directories(stevedore_scan_heap PUBLIC ${PROJECT_SOURCE_DIR})
stevedore_set_warnings(stevedore_scan_heap)
