# A minimal project that consumes hype, the way a user would.
cmake_minimum_required(VERSION 3.21)
project(hype_consumer LANGUAGES CXX)

option(CONSUMER_USE_SUBDIRECTORY "Use hype through add_subdirectory instead of find_package" OFF)
if(CONSUMER_USE_SUBDIRECTORY)
  add_subdirectory(${HYPE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/hype)
else()
  find_package(hype 0.1 CONFIG REQUIRED)
endif()

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE hype::hype)
