# The real MANNERS-DB cross-checks read not_normallized.csv with grace_data.
grace_add_test(data_llm_results_test SOURCES llm_results_test.cc LIBS grace_data_llm_results grace_data)
