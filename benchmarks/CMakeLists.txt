find_package(benchmark REQUIRED)
add_executable(retarget_benchmarks main.cpp kinematics.cpp qp.cpp step.cpp stream.cpp throughput.cpp)
target_link_libraries(retarget_benchmarks PRIVATE retarget::urdf retarget::io retarget_warnings benchmark::benchmark)
target_compile_definitions(retarget_benchmarks PRIVATE
  RETARGET_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  RETARGET_SHARED_DATA="${RETARGET_SHARED_DATA}")
