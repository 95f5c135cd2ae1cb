file(GLOB BENDIT_CORE_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/rod/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/model/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/solve/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/design/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/templates/*.cpp)

add_library(bendit_core STATIC ${BENDIT_CORE_SOURCES})
target_include_directories(bendit_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(bendit_core PUBLIC Eigen3::Eigen ${NLOPT_LIBRARIES} Threads::Threads)
target_compile_options(bendit_core PRIVATE -Wall -Wextra -Wpedantic)

if(BENDIT_PYTHON)
  find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  file(GLOB BENDIT_BINDING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bindings/*.cpp)
  pybind11_add_module(_native ${BENDIT_BINDING_SOURCES})
  target_link_libraries(_native PRIVATE bendit_core)
  target_compile_options(_native PRIVATE -Wall -Wextra)
  install(TARGETS _native DESTINATION bendit)
endif()

if(BENDIT_TESTS)
  find_package(GTest REQUIRED)
  file(GLOB BENDIT_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/*.cpp)
  add_executable(bendit_tests ${BENDIT_TEST_SOURCES})
  target_link_libraries(bendit_tests PRIVATE bendit_core GTest::gtest_main)
  target_compile_options(bendit_tests PRIVATE -Wall -Wextra)
  include(GoogleTest)
  gtest_discover_tests(bendit_tests DISCOVERY_TIMEOUT 60)
endif()

if(BENDIT_BENCH)
  find_package(benchmark REQUIRED)
  file(GLOB BENDIT_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
  foreach(src ${BENDIT_BENCH_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE bendit_core benchmark::benchmark)
  endforeach()
endif()
