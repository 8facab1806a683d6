grace_add_test(api_test SOURCES scores_test.cc scores_property_test.cc labels_test.cc model_info_test.cc
               LIBS grace_api_convert)
grace_add_test(api_convert_test SOURCES convert_test.cc convert_property_test.cc LIBS grace_api_convert)
