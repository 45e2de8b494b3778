# A minimal project that consumes hype, the way a user would.
cmake_minimum_required(VERSION 3.21)
project(hype_consumer LANGUAGES CXX)

option(CONSUMER_USE_SUBDIRECTORY "Use hype through add_subdirectory instead of find_package" OFF)
if(CONSUMER_USE_SUBDIRECTORY)
  add_subdirectory(${HYPE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/hype)
else()
  # The component io (hype::io, the scene file readers) is optional: found where it was installed and
  # its dependency pugixml is available.
  find_package(hype 0.1 CONFIG REQUIRED OPTIONAL_COMPONENTS io)
  # The installed weights are where the package says.
  if(NOT EXISTS "${HYPE_MODELS_DIR}/ngsim-realtime/unet-realtime.safetensors")
    message(FATAL_ERROR "hype_consumer: HYPE_MODELS_DIR (${HYPE_MODELS_DIR}) lacks ngsim-realtime/unet-realtime.safetensors")
  endif()
endif()

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE hype::hype)
if(TARGET hype::io)
  message(STATUS "hype_consumer: using the optional component hype::io")
  target_link_libraries(consumer PRIVATE hype::io)
  target_compile_definitions(consumer PRIVATE CONSUMER_HAS_HYPE_IO=1)
else()
  message(STATUS "hype_consumer: hype::io is not available, the reader is not compiled")
endif()
