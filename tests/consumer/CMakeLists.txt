# A downstream project, as a user would write it.
cmake_minimum_required(VERSION 3.20)
project(retarget_consumer LANGUAGES CXX)
find_package(retarget CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE retarget::urdf)
