# 6-DoF pose pieces (issue 4): orientation conventions, robust plane fit (Ceres), rectangle fit.
add_library(stevedore_pose STATIC
  orientation.cpp
  plane_fit.cpp
  rectangle_fit.cpp
)
target_include_directories(stevedore_pose PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(stevedore_pose PUBLIC stevedore_vision Ceres::ceres)
stevedore_set_warnings(stevedore_pose)
