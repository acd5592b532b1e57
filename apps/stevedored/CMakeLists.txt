add_executable(stevedored main.cpp)
target_link_libraries(stevedored PRIVATE stevedore_service stevedore_scan_heap)
stevedore_set_warnings(stevedored)
target_compile_definitions(stevedored PRIVATE STEVEDORE_VERSION="${PROJECT_VERSION}")
