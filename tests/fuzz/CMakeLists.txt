# Fuzz targets, one per input format read from outside (README "Proof of
# robustness"). Each <name>_fuzz.cc defines LLVMFuzzerTestOneInput.
#  - Every build: fuzz_<name>_replay = the target + replay_main.cc, and the
#    ctest fuzz_<name>_corpus feeding it corpus/<name>/ (no clang needed; in
#    the ASan build the replay runs under ASan + UBSan).
#  - GRACE_FUZZ=ON (clang): fuzz_<name>, the libFuzzer binary
#    (scripts/fuzz.sh NAME SECONDS); target grace_fuzz builds them all.
if(GRACE_FUZZ)
  add_custom_target(grace_fuzz)
endif()
add_library(grace_fuzz_replay_main STATIC replay_main.cc)
function(grace_fuzz_target name)
  cmake_parse_arguments(F "" "" "LIBS" ${ARGN})
  add_executable(fuzz_${name}_replay ${name}_fuzz.cc)
  target_link_libraries(fuzz_${name}_replay PRIVATE ${F_LIBS} grace_fuzz_replay_main)
  add_test(NAME fuzz_${name}_corpus
           COMMAND fuzz_${name}_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  set_tests_properties(fuzz_${name}_corpus PROPERTIES TIMEOUT 300 LABELS fuzz)
  if(GRACE_FUZZ)
    add_executable(fuzz_${name} ${name}_fuzz.cc)
    target_link_libraries(fuzz_${name} PRIVATE ${F_LIBS})
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    add_dependencies(grace_fuzz fuzz_${name})
  endif()
endfunction()

grace_fuzz_target(mannersdb_csv LIBS grace_data)
grace_fuzz_target(own_csv LIBS grace_data)
grace_fuzz_target(own_jsonl LIBS grace_data)
grace_fuzz_target(gate_artifact LIBS grace_ml_gate)
grace_fuzz_target(autoencoder_artifact LIBS grace_ml_nn)
grace_fuzz_target(openai_chat LIBS grace_llm)
grace_fuzz_target(openai_completions LIBS grace_llm)
grace_fuzz_target(replay LIBS grace_llm)
grace_fuzz_target(l2_record LIBS grace_llm)
grace_fuzz_target(proto_request LIBS grace_orchestrator_service grace_api_convert grace_proto)
