add_subdirectory(stevedore)
add_subdirectory(stevedored)
