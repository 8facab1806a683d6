# grace_data_csv: the strict RFC 4180 CSV reader (errors name file, line and
# column) every reader in common/data and the client's scene files use.
add_library(grace_data_csv STATIC csv.cc)
target_link_libraries(grace_data_csv PUBLIC grace_core)
