grace_add_test(api_test SOURCES scores_test.cc labels_test.cc model_info_test.cc LIBS grace_api_convert)
