# 6-DoF pose pieces (issue 4): orientation conventions, robust plane fit (Ceres), rectangle fit,
# face refinement. Their sources are compiled into stevedore_vision (vision/CMakeLists.txt)
# because DetectBoxes uses them; this target keeps the name for code that links only the pose.
add_library(stevedore_pose INTERFACE)
target_link_libraries(stevedore_pose INTERFACE stevedore_vision)
