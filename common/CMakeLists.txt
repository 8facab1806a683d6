add_library(grace_core STATIC core/status.cc core/schema.cc core/explanation.cc core/slot_scores.cc)
target_link_libraries(grace_core PUBLIC Threads::Threads)

foreach(dir data ml llm rpc)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

# proto <-> core conversions (grace_api_convert), shared by services and clients.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/api/CMakeLists.txt)
  add_subdirectory(api)
endif()
