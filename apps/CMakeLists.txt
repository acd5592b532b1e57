add_subdirectory(common)
add_subdirectory(stevedore)
add_subdirectory(stevedored)
