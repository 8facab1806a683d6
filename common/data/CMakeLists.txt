# grace_data: MANNERS-DB reader, the project's own dataset format, splits,
# statistics, the MANNERS-DB+ twin generator and its calibration. Research,
# tools and tests link it; no service does (tests/build/link_set_test.py).
add_subdirectory(csv)
add_subdirectory(llm_results)
add_subdirectory(sim_llm)
add_library(grace_data STATIC
  calibration.cc
  sim_llm_fit.cc
  mannersdb.cc
  own_format.cc
  own_format_read.cc
  own_format_rows.cc
  splits.cc
  stats.cc
  twin.cc
  twin_annotators.cc
  twin_disagreement.cc
  twin_scenes.cc
  twin_text.cc)
target_link_libraries(grace_data PUBLIC grace_core grace_data_csv grace_data_sim_llm
                      nlohmann_json::nlohmann_json spdlog::spdlog fmt::fmt)
