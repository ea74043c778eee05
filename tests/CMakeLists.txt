# Integration and end-to-end tests (Node: a real WebSocket client, a real browser) and benchmarks.
add_executable(bench_render bench/bench_render.cc)
target_link_libraries(bench_render PRIVATE egoexo_renderer egoexo_sim embree benchmark::benchmark)

add_executable(bench_sim bench/bench_sim.cc)
target_link_libraries(bench_sim PRIVATE egoexo_sim benchmark::benchmark)

add_executable(bench_buffer bench/bench_buffer.cc)
target_link_libraries(bench_buffer PRIVATE egoexo_server_lib egoexo_sim benchmark::benchmark)

find_program(NODE_EXECUTABLE node REQUIRED)
# Each Node test file is one ctest test; they start their own egoexo-server on a free port.
foreach(name integration/server integration/sessions integration/protocol e2e/page e2e/page_more e2e/page_pip)
  string(REPLACE "/" "_" test_name "${name}")
  add_test(NAME node_${test_name}
           COMMAND ${NODE_EXECUTABLE} --test --test-reporter=spec ${CMAKE_CURRENT_SOURCE_DIR}/${name}.test.mjs)
  set_tests_properties(node_${test_name} PROPERTIES
    ENVIRONMENT "EGOEXO_SERVER=$<TARGET_FILE:egoexo-server>;EGOEXO_TEST_OUTPUT=${CMAKE_BINARY_DIR}/test-output"
    TIMEOUT 300 RUN_SERIAL TRUE)
endforeach()
# A smoke run of the benchmark so that it cannot rot (times are not asserted).
add_test(NAME bench_render_smoke COMMAND bench_render --benchmark_filter=BM_Render/w:640/h:480/threads:1 --benchmark_min_time=0.01)
