cmake_minimum_required(VERSION 3.20)
project(bendit LANGUAGES CXX VERSION 0.1.0)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")

option(BENDIT_PYTHON "Build the pybind11 module" ${SKBUILD})
option(BENDIT_TESTS "Build the GoogleTest suite" ON)
option(BENDIT_BENCH "Build the Google Benchmark harness" ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(NLopt REQUIRED)
find_package(Threads REQUIRED)

if(BENDIT_TESTS)
  enable_testing()
endif()
add_subdirectory(native)
