cmake_minimum_required(VERSION 3.20)
project(retarget VERSION 0.1.0 DESCRIPTION "Whole-body human-to-humanoid motion retargeting"
        LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(RETARGET_BUILD_TESTS "Build the test suite" ${PROJECT_IS_TOP_LEVEL})
option(RETARGET_BUILD_BENCHMARKS "Build retarget_benchmarks" ${PROJECT_IS_TOP_LEVEL})
option(RETARGET_BUILD_EXAMPLES "Build the examples and tools" ${PROJECT_IS_TOP_LEVEL})
option(RETARGET_BUILD_FUZZERS "Build the libFuzzer targets (clang; scripts/sanitize.sh)" OFF)

include(GNUInstallDirs)
set(RETARGET_SHARED_DATA "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Third-party robots and motions used by tests and benchmarks when present")

# --- retarget::retarget: the header-only core, Eigen alone.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
add_library(retarget INTERFACE)
add_library(retarget::retarget ALIAS retarget)
target_include_directories(retarget INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(retarget INTERFACE cxx_std_20)
target_link_libraries(retarget INTERFACE Eigen3::Eigen)

# --- retarget::urdf: the URDF loader, which adds urdfdom.
find_package(urdfdom REQUIRED)
find_package(tinyxml2 REQUIRED)
add_library(retarget_urdf INTERFACE)
add_library(retarget::urdf ALIAS retarget_urdf)
set_target_properties(retarget_urdf PROPERTIES EXPORT_NAME urdf)
target_link_libraries(retarget_urdf INTERFACE retarget urdfdom::urdfdom_model tinyxml2::tinyxml2)

# --- retarget::io: motion readers (MVNX with tinyxml2, BVH) and mapping files (yaml-cpp).
find_package(yaml-cpp REQUIRED)
add_library(retarget_io INTERFACE)
add_library(retarget::io ALIAS retarget_io)
set_target_properties(retarget_io PROPERTIES EXPORT_NAME io)
target_link_libraries(retarget_io INTERFACE retarget tinyxml2::tinyxml2 yaml-cpp)

# Warnings for everything this project compiles (not propagated to consumers).
add_library(retarget_warnings INTERFACE)
target_compile_options(retarget_warnings INTERFACE -Wall -Wextra -Wpedantic)

# The `retarget` command (built by default, installed with the package).
option(RETARGET_BUILD_TOOLS "Build the retarget command" ON)
if(RETARGET_BUILD_TOOLS)
  # The report page's template, embedded at build time (cmake/embed_report.cmake).
  set(report_assets ${CMAKE_CURRENT_SOURCE_DIR}/tools/report/report.html
    ${CMAKE_CURRENT_SOURCE_DIR}/tools/report/report.css ${CMAKE_CURRENT_SOURCE_DIR}/tools/report/report.js)
  add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/report_assets.hpp
    COMMAND ${CMAKE_COMMAND} -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/tools/report
      -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/generated/report_assets.hpp
      -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_report.cmake
    DEPENDS ${report_assets} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_report.cmake
    COMMENT "Embedding the report page")
  add_executable(retarget_cli tools/retarget.cpp tools/live.cpp ${CMAKE_CURRENT_BINARY_DIR}/generated/report_assets.hpp)
  target_include_directories(retarget_cli PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
  set_target_properties(retarget_cli PROPERTIES OUTPUT_NAME retarget)
  target_link_libraries(retarget_cli PRIVATE retarget_urdf retarget_io retarget_warnings)
  target_compile_definitions(retarget_cli PRIVATE RETARGET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  install(TARGETS retarget_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

if(RETARGET_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(RETARGET_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(RETARGET_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(RETARGET_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()

# --- Install: headers, targets, retargetConfig.cmake for find_package(retarget CONFIG).
include(CMakePackageConfigHelpers)
install(DIRECTORY include/retarget DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS retarget retarget_urdf retarget_io EXPORT retargetTargets)
install(EXPORT retargetTargets NAMESPACE retarget:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/retarget)
configure_package_config_file(cmake/retargetConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/retargetConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/retarget)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/retargetConfigVersion.cmake
  COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/retargetConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/retargetConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/retarget)
install(DIRECTORY models/ DESTINATION ${CMAKE_INSTALL_DATADIR}/retarget/models)
install(DIRECTORY configs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/retarget/configs)
