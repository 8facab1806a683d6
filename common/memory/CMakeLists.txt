# grace_memory: the preference memory (remembered explanations per user)
# with its SQLite and Redis tiers, and recall by similar scenes.
add_library(grace_memory STATIC memory_store.cc sqlite_memory.cc redis_memory.cc recall.cc)
target_link_libraries(grace_memory PUBLIC grace_core PRIVATE grace_store nlohmann_json::nlohmann_json)
