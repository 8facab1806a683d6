grace_add_test(store_spec_test SOURCES store_spec_test.cc LIBS grace_store)
