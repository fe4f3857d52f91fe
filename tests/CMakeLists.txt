find_package(Catch2 2 REQUIRED)
find_package(rapidcheck REQUIRED)
# KDL and kdl_parser (Debian liborocos-kdl-dev, libkdl-parser-dev): the independent kinematics
# the tests compare against. Their CMake files pull in ROS packaging, so link them directly.
find_library(OROCOS_KDL_LIBRARY orocos-kdl REQUIRED)
find_library(KDL_PARSER_LIBRARY kdl_parser REQUIRED)
find_path(KDL_PARSER_INCLUDE_DIR kdl_parser/kdl_parser.hpp REQUIRED)
# MuJoCo (Debian libmujoco-dev): the independent reading of MJCF files the MJCF tests compare to.
# Its CMake file names an include folder Debian does not ship (qhull's): link it directly.
find_library(MUJOCO_LIBRARY mujoco REQUIRED)
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)

add_executable(retarget_tests
  main.cpp
  test_so3.cpp
  test_model.cpp
  test_kinematics.cpp
  test_generators.cpp
  test_qp.cpp
  test_retargeter.cpp
  test_io.cpp
  test_mapping.cpp
  test_faults.cpp
  test_smoothing.cpp
  test_balance.cpp
  test_balance_bar.cpp
  test_quality.cpp
  test_calibration.cpp
  test_recovery.cpp
  test_limb_order.cpp
  test_mjcf.cpp
  test_skeletons.cpp
  test_init_map.cpp
  test_live.cpp
  allocation_counter.cpp)
target_link_libraries(retarget_tests PRIVATE retarget::urdf retarget::io retarget_warnings Catch2::Catch2
  rapidcheck rapidcheck_catch ${KDL_PARSER_LIBRARY} ${OROCOS_KDL_LIBRARY} ${MUJOCO_LIBRARY})
target_include_directories(retarget_tests PRIVATE ${KDL_PARSER_INCLUDE_DIR} ${MUJOCO_INCLUDE_DIR})
target_compile_definitions(retarget_tests PRIVATE
  RETARGET_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  RETARGET_SHARED_DATA="${RETARGET_SHARED_DATA}")

# Catch2's runner itself needs no optimisation: -O0 compiles it in two thirds of the time.
set_source_files_properties(main.cpp PROPERTIES COMPILE_OPTIONS -O0)

include(Catch)
# --warn NoTests: a name ctest mangles (CMake splits names at ";") fails instead of running
# nothing and passing.
catch_discover_tests(retarget_tests EXTRA_ARGS --warn NoTests)

# Build and packaging checks (every header on its own, find_package from an install, a
# compile-time rejection): compile-only properties, skipped by the sanitizer build, which
# would only repeat them more slowly.
option(RETARGET_PACKAGING_CHECKS "Header, install and compile-failure checks" ON)
if(RETARGET_PACKAGING_CHECKS)
# Every public header compiles on its own (one translation unit each, built with `all`).
file(GLOB_RECURSE public_headers RELATIVE ${PROJECT_SOURCE_DIR}/include
  CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/include/retarget/*.hpp)
set(header_units "")
foreach(header IN LISTS public_headers)
  string(REPLACE "/" "__" unit ${header})
  set(HEADER ${header})
  configure_file(header_compiles.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/headers/${unit}.cpp @ONLY)
  list(APPEND header_units ${CMAKE_CURRENT_BINARY_DIR}/headers/${unit}.cpp)
endforeach()
add_library(retarget_header_check OBJECT ${header_units})
target_link_libraries(retarget_header_check PRIVATE retarget::urdf retarget::io retarget_warnings)

# find_package(retarget) from an install: install into a scratch prefix, then configure, build
# and run a consumer project against it.
add_test(NAME install.consumer_builds_against_installed_package
  COMMAND ${CMAKE_COMMAND}
    -DBUILD_DIR=${PROJECT_BINARY_DIR}
    -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_test
    -DMODEL=${PROJECT_SOURCE_DIR}/models/retarget_humanoid.urdf
    -P ${CMAKE_CURRENT_SOURCE_DIR}/install_test.cmake)

# A backend that ignores rows with a constraint that writes them must fail to compile, with a
# sentence (docs/design.md §3: "an impossible combination fails to compile with a sentence").
add_executable(retarget_compile_fail_rows EXCLUDE_FROM_ALL compile_fail/rows_without_inequalities.cpp)
target_link_libraries(retarget_compile_fail_rows PRIVATE retarget::retarget)
add_test(NAME compile_fail.rows_without_inequalities
  COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target retarget_compile_fail_rows)
set_tests_properties(compile_fail.rows_without_inequalities PROPERTIES
  PASS_REGULAR_EXPRESSION "this QP backend ignores general rows")
endif()

# The examples run: the demo on the shipped humanoid, the host loop for 2 s of its 200 Hz ticks
# (it exits non-zero when a tick does not return Ok).
if(TARGET retarget_host_loop)
  add_test(NAME example.demo COMMAND retarget_demo)
  add_test(NAME example.host_loop COMMAND retarget_host_loop 2)
  set_tests_properties(example.host_loop PROPERTIES FAIL_REGULAR_EXPRESSION "nan")
endif()

# The command: the demo runs end to end; bad input exits non-zero with a one-line reason.
if(TARGET retarget_cli)
  add_test(NAME cli.demo COMMAND retarget_cli demo --out ${CMAKE_CURRENT_BINARY_DIR}/demo.csv)
  set_tests_properties(cli.demo PROPERTIES PASS_REGULAR_EXPRESSION "wrote .*demo.csv")
  add_test(NAME cli.info COMMAND retarget_cli info ${PROJECT_SOURCE_DIR}/models/retarget_humanoid.urdf)
  set_tests_properties(cli.info PROPERTIES PASS_REGULAR_EXPRESSION "32 independent joints")
  if(EXISTS ${RETARGET_SHARED_DATA}/robots/mjcf/fourier_n1/n1.xml)
    # An MJCF file is told from a URDF by its root element; its free joint makes the base float.
    add_test(NAME cli.info_mjcf COMMAND retarget_cli info ${RETARGET_SHARED_DATA}/robots/mjcf/fourier_n1/n1.xml)
    set_tests_properties(cli.info_mjcf PROPERTIES PASS_REGULAR_EXPRESSION
      "robot 'N1' [^\n]*: 30 links, 23 independent joints, nv = 29, floating base, mass 39.727 kg")
  endif()
  # init-map writes a mapping that the command reads back and resolves before it says so.
  add_test(NAME cli.init_map COMMAND retarget_cli init-map
    ${PROJECT_SOURCE_DIR}/models/retarget_humanoid.urdf --out ${CMAKE_CURRENT_BINARY_DIR}/drafted.yaml)
  set_tests_properties(cli.init_map PROPERTIES PASS_REGULAR_EXPRESSION
    "wrote [^\n]*drafted.yaml: 15 links with the base, feet found")
  add_test(NAME cli.bad_motion COMMAND retarget_cli run
    --robot ${PROJECT_SOURCE_DIR}/models/retarget_humanoid.urdf
    --map ${PROJECT_SOURCE_DIR}/configs/retarget_humanoid.yaml
    --motion ${CMAKE_CURRENT_BINARY_DIR}/missing.mvnx --out ${CMAKE_CURRENT_BINARY_DIR}/never.csv)
  set_tests_properties(cli.bad_motion PROPERTIES WILL_FAIL TRUE)
  # The report page in headless Chromium (Debian chromium, npm playwright-core in
  # build/browser: scripts/test.sh installs both when missing).
  find_program(RETARGET_NODE node)
  find_program(RETARGET_CHROMIUM chromium)
  set(browser_dir ${PROJECT_BINARY_DIR}/browser)
  if(RETARGET_NODE AND RETARGET_CHROMIUM AND EXISTS ${browser_dir}/node_modules/playwright-core)
    add_test(NAME report.browser COMMAND ${CMAKE_COMMAND} -DCLI=$<TARGET_FILE:retarget_cli>
      -DNODE=${RETARGET_NODE} -DBROWSER_DIR=${browser_dir} -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}
      -DNAME=demo "-DRUN_ARGS=demo" -P ${CMAKE_CURRENT_SOURCE_DIR}/browser/run_browser_test.cmake)
    if(EXISTS ${RETARGET_SHARED_DATA}/motions/bvh/13_26.bvh)
      # The acceptance case: all of 13_26.bvh onto iCub, under 5 MB.
      add_test(NAME report.browser_icub_13_26 COMMAND ${CMAKE_COMMAND}
        -DCLI=$<TARGET_FILE:retarget_cli> -DNODE=${RETARGET_NODE} -DBROWSER_DIR=${browser_dir}
        -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR} -DNAME=icub_13_26 -DMAX_BYTES=5000000
        "-DRUN_ARGS=run;--robot;${RETARGET_SHARED_DATA}/robots/icub/iCubGazeboV2_5.urdf;--map;${PROJECT_SOURCE_DIR}/configs/icub.yaml;--motion;${RETARGET_SHARED_DATA}/motions/bvh/13_26.bvh"
        -P ${CMAKE_CURRENT_SOURCE_DIR}/browser/run_browser_test.cmake)
    endif()
  else()
    message(STATUS "report.browser not registered: needs node, chromium and "
                   "${browser_dir}/node_modules/playwright-core (scripts/test.sh installs them)")
  endif()
  if(EXISTS ${RETARGET_SHARED_DATA}/motions/bvh/13_26.bvh)
    # --converge end to end: every frame settled, the summary says so and counts the frames
    # faster than the velocity limits.
    add_test(NAME cli.converge COMMAND retarget_cli run
      --robot ${RETARGET_SHARED_DATA}/robots/baxter/baxter.urdf
      --map ${PROJECT_SOURCE_DIR}/configs/baxter.yaml
      --motion ${RETARGET_SHARED_DATA}/motions/bvh/13_26.bvh
      --out ${CMAKE_CURRENT_BINARY_DIR}/baxter_13_26_converged.csv --converge)
    set_tests_properties(cli.converge PROPERTIES PASS_REGULAR_EXPRESSION
      "converge: every frame solved to convergence.*joint velocity limits: exceeded between [1-9][0-9]* of 3028 frames")
  endif()
  if(EXISTS ${RETARGET_SHARED_DATA}/motions/mvnx/test_mocap.mvnx AND TARGET retarget_joint_listener)
    add_test(NAME cli.stream_replay COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_stream.sh
      $<TARGET_FILE:retarget_cli> $<TARGET_FILE:retarget_joint_listener> ${RETARGET_SHARED_DATA}/robots/icub/iCubGazeboV2_5.urdf
      ${PROJECT_SOURCE_DIR}/configs/icub.yaml ${RETARGET_SHARED_DATA}/motions/mvnx/test_mocap.mvnx
      ${CMAKE_CURRENT_BINARY_DIR} 39763)
    set_tests_properties(cli.stream_replay PROPERTIES TIMEOUT 300)
    add_test(NAME example.host_loop_stream COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/host_loop_stream.sh
      $<TARGET_FILE:retarget_cli> $<TARGET_FILE:retarget_host_loop>
      ${RETARGET_SHARED_DATA}/motions/mvnx/test_mocap.mvnx 39765)
    set_tests_properties(example.host_loop_stream PROPERTIES TIMEOUT 120
      WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  endif()
  add_test(NAME cli.deterministic COMMAND ${CMAKE_COMMAND} -DCLI=$<TARGET_FILE:retarget_cli>
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_deterministic.cmake)
endif()
