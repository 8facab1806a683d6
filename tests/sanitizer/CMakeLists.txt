# Canaries: each plants one defect of the kind its sanitizer exists to find
# and is expected to die with that sanitizer's report. check_canary.sh turns
# "died with a report naming the canary" into a passing test, so a suite that
# has stopped catching defects (options lost, a suppression too broad, the
# runtime not linked) fails. Built only in the sanitizer builds: without the
# sanitizer the planted defect is plain undefined behaviour.
set(check ${CMAKE_CURRENT_SOURCE_DIR}/check_canary.sh)
if(GRACE_SANITIZE)
  add_executable(sanitizer_canary_uaf canary_uaf.cc)
  add_test(NAME sanitizer_canary_asan
           COMMAND sh ${check} $<TARGET_FILE:sanitizer_canary_uaf> "AddressSanitizer: heap-use-after-free"
                   PlantedUseAfterFree)
  # The report must reach the test's output (not the suite's log_path files,
  # which the suite requires to stay empty). Both variables: clang's combined
  # ASan + UBSan runtime takes log_path from UBSAN_OPTIONS too.
  set_tests_properties(sanitizer_canary_asan PROPERTIES TIMEOUT 60 LABELS sanitizer_canary
                       ENVIRONMENT "ASAN_OPTIONS=halt_on_error=1:detect_leaks=1;UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1")
endif()
if(GRACE_TSAN)
  add_executable(sanitizer_canary_race canary_race.cc)
  target_link_libraries(sanitizer_canary_race PRIVATE Threads::Threads)
  add_test(NAME sanitizer_canary_tsan
           COMMAND sh ${check} $<TARGET_FILE:sanitizer_canary_race> "ThreadSanitizer: data race" PlantedRace)
  # The suite's suppressions stay on: they must not hide a race in project code.
  set_tests_properties(sanitizer_canary_tsan PROPERTIES TIMEOUT 60 LABELS sanitizer_canary
                       ENVIRONMENT "TSAN_OPTIONS=halt_on_error=1:ignore_noninstrumented_modules=1:suppressions=${PROJECT_SOURCE_DIR}/tests/sanitizer/tsan.supp")
  # The same kind of race inside gRPC's callbacks: a real rpc::Server whose
  # handler (two unary calls) or reactor (two streams), or the completion
  # callbacks of two client calls, race on project data,
  # with the hand-over annotations (common/rpc/handover_reactor.h) in place.
  # Proves that the annotations order each call after its own hand-overs only
  # and that tsan.supp hides nothing under gRPC's callback frames.
  add_executable(sanitizer_canary_handler_race canary_handler_race.cc)
  target_link_libraries(sanitizer_canary_handler_race PRIVATE grace_rpc grace_proto)
  foreach(mode handler reaction client)
    if(mode STREQUAL "handler")
      set(planted PlantedHandlerRace)
    elseif(mode STREQUAL "reaction")
      set(planted PlantedReactionRace)
    else()
      set(planted PlantedClientRace)
    endif()
    add_test(NAME sanitizer_canary_tsan_${mode}
             COMMAND sh ${check} $<TARGET_FILE:sanitizer_canary_handler_race> "ThreadSanitizer: data race" ${planted}
                     ${mode})
    set_tests_properties(sanitizer_canary_tsan_${mode} PROPERTIES TIMEOUT 120 LABELS sanitizer_canary
                         ENVIRONMENT "TSAN_OPTIONS=halt_on_error=1:ignore_noninstrumented_modules=1:suppressions=${PROJECT_SOURCE_DIR}/tests/sanitizer/tsan.supp")
  endforeach()
  # Not a canary, it must pass; labelled sanitizer_canary so that every TSan
  # run (which selects that label) includes it.
  add_executable(sanitizer_protobuf_map_abi protobuf_map_abi.cc)
  target_link_libraries(sanitizer_protobuf_map_abi PRIVATE grace_proto)
  add_test(NAME sanitizer_protobuf_map_abi COMMAND sanitizer_protobuf_map_abi)
  set_tests_properties(sanitizer_protobuf_map_abi PROPERTIES TIMEOUT 60 LABELS sanitizer_canary)
endif()

# The TSan suite's report triage (triage_tsan.py) on saved reports: the one
# known gRPC shape passes, and the same report with the earlier stack
# restored, a project frame on top or memory gRPC did not allocate fails.
# In every build (Python only), labelled so the TSan suite runs it too.
find_program(GRACE_PYTHON3 python3)
if(GRACE_PYTHON3)
  set(triage ${CMAKE_CURRENT_SOURCE_DIR}/triage_tsan.py)
  set(samples ${CMAKE_CURRENT_SOURCE_DIR}/triage_samples)
  add_test(NAME sanitizer_triage_known COMMAND ${GRACE_PYTHON3} ${triage} ${samples}/known_tag_dispatch.txt)
  foreach(sample restored_earlier_stack project_frame_on_top not_grpc_memory)
    add_test(NAME sanitizer_triage_${sample} COMMAND ${GRACE_PYTHON3} ${triage} ${samples}/${sample}.txt)
    # Its verdict, not only a non-zero exit (a crash of the script would be one).
    set_tests_properties(sanitizer_triage_${sample} PROPERTIES PASS_REGULAR_EXPRESSION "UNEXPLAINED report")
  endforeach()
  set_tests_properties(sanitizer_triage_known sanitizer_triage_restored_earlier_stack sanitizer_triage_project_frame_on_top
                       sanitizer_triage_not_grpc_memory PROPERTIES LABELS sanitizer_canary TIMEOUT 30)
endif()
