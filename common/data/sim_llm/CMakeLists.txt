# grace_data_sim_llm: the simulated LLM and the twin's consensus model it
# answers from, with the platform-stable randomness (random.h) the twin and
# the splits share. The llm service's sim backend links this part of
# common/data and nothing else of it.
add_library(grace_data_sim_llm STATIC consensus.cc sim_llm.cc)
target_link_libraries(grace_data_sim_llm PUBLIC grace_core)
