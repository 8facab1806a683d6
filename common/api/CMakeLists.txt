# proto <-> core conversions shared by every service adapter and client:
# scenes, actions, labels and errors (convert.h), score lists (scores.h), and
# the ModelInfo every GetModelInfo answers (model_info.h).
add_library(grace_api_convert STATIC convert.cc scores.cc model_info.cc)
target_link_libraries(grace_api_convert PUBLIC grace_core grace_proto nlohmann_json::nlohmann_json PRIVATE grace_security)
