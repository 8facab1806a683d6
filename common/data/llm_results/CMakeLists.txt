# grace_data_llm_results: the MANNERS-DB LLM result files (recorded answer
# probabilities per test scene x action), without the dataset library: the
# llm service's replay backend serves them.
add_library(grace_data_llm_results STATIC llm_results.cc)
target_link_libraries(grace_data_llm_results PUBLIC grace_core grace_data_csv)
