add_subdirectory(stevedore)
