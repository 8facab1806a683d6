grace_add_test(memory_test SOURCES memory_test.cc LIBS grace_memory grace_store)
