# One library per folder (see each folder's CMakeLists.txt):
#   core/  grace_core        scene schema, actions, explanations, Status
#   data/  grace_data        datasets, twin; data/csv, data/llm_results, data/sim_llm
#   ml/    grace_ml_gate, grace_ml_nn   the served models (ml/gate, ml/nn)
#   eval/  grace_eval        research: weak labels, CV, Table I-III, artifact training
#   store/ grace_store       sqlite:PATH / redis:// tiers (SQLite file, Redis pool)
#   llm/   grace_llm         prompts, backends, top-k cache
#   memory/ grace_memory     preference memory (remembered explanations per user)
#   rpc/   grace_rpc         server bootstrap, channels
#   api/   grace_api_convert proto <-> core conversions
#   security/ grace_security  token digests, client table, permissions, private CA
add_library(grace_core STATIC core/status.cc core/schema.cc core/explanation.cc core/slot_scores.cc core/utf8.cc core/log_mark.cc)
target_link_libraries(grace_core PUBLIC Threads::Threads)

add_subdirectory(security)
add_subdirectory(data)
add_subdirectory(ml)
add_subdirectory(eval)
add_subdirectory(store)
add_subdirectory(llm)
add_subdirectory(memory)
add_subdirectory(rpc)
add_subdirectory(api)
