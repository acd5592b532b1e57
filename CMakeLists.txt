cmake_minimum_required(VERSION 3.25)
# C is enabled because Debian's PCL config drags in VTK, whose VTK::mpi target needs MPI::MPI_C.
project(stevedore VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  message(STATUS "No build type given: using Release (set CMAKE_BUILD_TYPE to override)")
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(StevedoreWarnings)
include(GNUInstallDirs)

option(STEVEDORE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(STEVEDORE_BUILD_BENCH "Build the Google Benchmark binaries" ON)

find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(MPI COMPONENTS C)  # must precede PCL (see above)
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree search features io octree sample_consensus filters segmentation)
# No imgcodecs in the product: it loads ~110 more shared objects (GDAL, Poppler, HDF5, ...) into
# every process; pictures are written with libpng (vision/io/png.hpp). Tests read them back
# with OpenCV's decoder (the opencv_imgcodecs target).
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc)
find_package(PNG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

# PCL's config sets include dirs and definitions globally-free via PCL_INCLUDE_DIRS; wrap the
# component libraries we use in one interface target so layers link exactly what they need.
add_library(stevedore_pcl INTERFACE)
target_include_directories(stevedore_pcl SYSTEM INTERFACE ${PCL_INCLUDE_DIRS})
target_link_libraries(stevedore_pcl INTERFACE pcl_common Eigen3::Eigen)

find_package(Ceres 2.1 REQUIRED)
add_subdirectory(core)
add_subdirectory(vision)
add_subdirectory(vision/pose)
add_subdirectory(vision/segmenters)
add_subdirectory(plc)
add_subdirectory(sim)
add_subdirectory(sensors)
# gRPC: the CONFIG package needs protobuf-compiler-grpc; protobuf itself is found in module mode.
find_package(Protobuf 3.21 REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(yaml-cpp REQUIRED)
add_subdirectory(proto)
add_subdirectory(record)
add_subdirectory(replay)
add_subdirectory(service)
add_subdirectory(apps)
include(StevedorePackage)  # install rules and the .deb (docs/install.md)

if(STEVEDORE_BUILD_TESTS OR STEVEDORE_BUILD_BENCH)
  add_subdirectory(tests/support)
endif()
if(STEVEDORE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(STEVEDORE_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
