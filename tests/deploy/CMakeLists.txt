# Checks of deploy/ and docker/ (Python with PyYAML, yamllint, promtool,
# kubectl), the live Prometheus scrape test, and the compose stack in
# containers (tests/containers/). They are not GoogleTest binaries: each is
# one ctest test; exit code 77 = skipped (a needed binary or tool is missing).
set(deploy_env
  GRACE_SOURCE_DIR=${PROJECT_SOURCE_DIR}
  GRACE_BINARY_DIR=${PROJECT_BINARY_DIR}
  GRACE_MANNERSDB_DIR=${GRACE_MANNERSDB_DIR})
set(py /usr/bin/python3)  # the Debian python with PyYAML (python3-yaml)
set(here ${CMAKE_CURRENT_SOURCE_DIR})
set(prom ${PROJECT_SOURCE_DIR}/deploy/prometheus)

# A tool the CI installs (.ci/packages.txt); missing here = setup error, but
# say so instead of failing obscurely.
function(deploy_tool_test name tool)
  find_program(tool_${tool} ${tool})
  if(tool_${tool})
    add_test(NAME ${name} COMMAND ${tool_${tool}} ${ARGN})
  else()
    add_test(NAME ${name} COMMAND sh -c "echo 'SKIPPED: ${tool} not installed (apt-get install ${tool})'; exit 77")
  endif()
  set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120 LABELS deploy)
endfunction()

deploy_tool_test(deploy_yamllint yamllint -s -c ${PROJECT_SOURCE_DIR}/deploy/.yamllint ${PROJECT_SOURCE_DIR}/deploy)
deploy_tool_test(deploy_promtool_check_config promtool check config ${prom}/prometheus.yml ${prom}/prometheus-k8s.yml)
deploy_tool_test(deploy_promtool_check_rules promtool check rules ${prom}/alerts.yml)
deploy_tool_test(deploy_promtool_test_rules promtool test rules ${prom}/alerts_test.yml)

foreach(t structure flags prometheus_scrape)
  add_test(NAME deploy_${t} COMMAND ${py} ${here}/${t}_test.py)
  set_tests_properties(deploy_${t} PROPERTIES ENVIRONMENT "${deploy_env}" SKIP_RETURN_CODE 77 TIMEOUT 300
                       LABELS deploy)
endforeach()
# The live test starts processes on loopback ports; run it alone.
set_tests_properties(deploy_prometheus_scrape PROPERTIES RUN_SERIAL TRUE)

# The rendered Kubernetes base (kubectl kustomize, offline; skipped without kubectl).
add_test(NAME deploy_k8s_render COMMAND ${py} ${here}/k8s_render_test.py)
set_tests_properties(deploy_k8s_render PROPERTIES ENVIRONMENT "${deploy_env}" SKIP_RETURN_CODE 77 TIMEOUT 300
                     LABELS deploy)

# The compose stack in podman containers (tests/containers/compose_test.py):
# installs podman and mmdebstrap when missing and makes the base image when
# missing (cold: minutes, network-bound), then builds the images from this
# build's binaries. Run alone with `ctest -L containers`; leave out with
# `ctest -LE containers`. Skipped when containers cannot run here.
add_test(NAME containers_compose COMMAND ${py} ${PROJECT_SOURCE_DIR}/tests/containers/compose_test.py)
set_tests_properties(containers_compose PROPERTIES ENVIRONMENT "${deploy_env}" SKIP_RETURN_CODE 77 TIMEOUT 3600
                     LABELS containers RUN_SERIAL TRUE)
