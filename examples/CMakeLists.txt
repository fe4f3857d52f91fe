add_executable(retarget_demo demo.cpp)
target_link_libraries(retarget_demo PRIVATE retarget::urdf retarget_warnings)
target_compile_definitions(retarget_demo PRIVATE RETARGET_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")

add_executable(retarget_generate_models generate_models.cpp)
target_link_libraries(retarget_generate_models PRIVATE retarget::retarget retarget_warnings)

add_executable(retarget_host_loop host_loop.cpp)
target_link_libraries(retarget_host_loop PRIVATE retarget::retarget retarget_warnings)

add_executable(retarget_joint_listener joint_listener.cpp)
target_link_libraries(retarget_joint_listener PRIVATE retarget::retarget retarget_warnings)
