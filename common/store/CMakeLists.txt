# grace_store: the persistent tiers' plumbing shared by the LLM's L2 cache
# and the preference memory: the none | sqlite:PATH | redis://HOST:PORT[/DB]
# spelling, a SQLite file with a schema version, a Redis connection pool.
add_library(grace_store STATIC store_spec.cc sqlite_db.cc redis_client.cc)
target_include_directories(grace_store PUBLIC ${HIREDIS_INCLUDE_DIR})
target_link_libraries(grace_store PUBLIC grace_core SQLite::SQLite3 ${HIREDIS_LIBRARY})
