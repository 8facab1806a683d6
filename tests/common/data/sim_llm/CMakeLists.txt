# The scenes come from the twin generator (grace_data).
grace_add_test(data_sim_llm_test SOURCES sim_llm_test.cc LIBS grace_data_sim_llm grace_data)
