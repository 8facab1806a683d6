grace_add_test(data_csv_test SOURCES csv_test.cc LIBS grace_data_csv)
