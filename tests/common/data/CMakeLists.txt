add_subdirectory(csv)
add_subdirectory(llm_results)
add_subdirectory(sim_llm)
grace_add_test(data_test
  SOURCES mannersdb_test.cc splits_test.cc stats_test.cc own_format_test.cc twin_test.cc
  LIBS grace_data)
grace_add_test(twin_calibration_test SOURCES twin_calibration_test.cc LIBS grace_data)
