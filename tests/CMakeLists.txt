# Integration and end-to-end tests (Node: a real WebSocket client, a real browser) and benchmarks.
# Where tests write their files: made here, so that no test depends on another having run first
# (egoexo_eob_eval_smoke failed in a fresh build when it ran before every Node test).
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/test-output)
add_executable(bench_render bench/bench_render.cc)
target_link_libraries(bench_render PRIVATE egoexo_renderer egoexo_sim egoexo_ground embree benchmark::benchmark)

add_executable(bench_backends bench/bench_backends.cc)
target_link_libraries(bench_backends PRIVATE egoexo_renderer egoexo_sim benchmark::benchmark)

add_executable(bench_sim bench/bench_sim.cc)
target_link_libraries(bench_sim PRIVATE egoexo_sim benchmark::benchmark)

add_executable(bench_slam bench/bench_slam.cc)
target_link_libraries(bench_slam PRIVATE egoexo_slam egoexo_sim benchmark::benchmark)

add_executable(bench_ground bench/bench_ground.cc)
target_link_libraries(bench_ground PRIVATE egoexo_ground_slam egoexo_pipeline egoexo_sim egoexo_renderer benchmark::benchmark)

add_executable(bench_record bench/bench_record.cc)
target_link_libraries(bench_record PRIVATE egoexo_server_lib egoexo_sim benchmark::benchmark)

add_executable(bench_buffer bench/bench_buffer.cc)
target_link_libraries(bench_buffer PRIVATE egoexo_server_lib egoexo_sim benchmark::benchmark)

find_program(NODE_EXECUTABLE node REQUIRED)
# Node 18 (Debian 12's) is the oldest tested; -DNODE_EXECUTABLE=... runs the tests with another.
execute_process(COMMAND ${NODE_EXECUTABLE} --version OUTPUT_VARIABLE EGOEXO_NODE_VERSION
                OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE node_rc)
string(REGEX MATCH "^v([0-9]+)" _ "${EGOEXO_NODE_VERSION}")
if(NOT node_rc EQUAL 0 OR NOT CMAKE_MATCH_1 OR CMAKE_MATCH_1 LESS 18)
  message(FATAL_ERROR "the tests need Node.js 18 or later; ${NODE_EXECUTABLE} says '${EGOEXO_NODE_VERSION}'")
endif()
# Node 20.19 and 22.7 and later guess a .js file's module type from its syntax; Debian 12's Node 18
# does not, and reads a .js outside a "type": "module" scope as CommonJS. Where Node knows the
# flag, the guess is turned off so that a newer Node cannot hide a missing declaration (issue 27;
# node_node18 checks the declarations and the npm packages on any Node).
set(EGOEXO_NODE_TEST ${NODE_EXECUTABLE} --test --test-reporter=spec)
execute_process(COMMAND ${NODE_EXECUTABLE} --no-experimental-detect-module -e 0
                RESULT_VARIABLE detect_rc OUTPUT_QUIET ERROR_QUIET)
if(detect_rc EQUAL 0)
  list(APPEND EGOEXO_NODE_TEST --no-experimental-detect-module)
  message(STATUS "Node ${EGOEXO_NODE_VERSION}: tests run with --no-experimental-detect-module")
else()
  message(STATUS "Node ${EGOEXO_NODE_VERSION}: no syntax detection to turn off")
endif()
add_test(NAME node_node18 COMMAND ${EGOEXO_NODE_TEST} ${CMAKE_CURRENT_SOURCE_DIR}/lib/node18.test.mjs)
add_test(NAME node_web_hud COMMAND ${EGOEXO_NODE_TEST} ${CMAKE_CURRENT_SOURCE_DIR}/web/hud.test.mjs)
add_test(NAME node_web_link_status COMMAND ${EGOEXO_NODE_TEST} ${CMAKE_CURRENT_SOURCE_DIR}/web/link_status.test.mjs)
add_test(NAME node_web_instruments COMMAND ${EGOEXO_NODE_TEST} ${CMAKE_CURRENT_SOURCE_DIR}/web/instruments.test.mjs)
add_test(NAME node_web_timeline COMMAND ${EGOEXO_NODE_TEST} ${CMAKE_CURRENT_SOURCE_DIR}/web/timeline.test.mjs)
add_test(NAME node_web_cues COMMAND ${EGOEXO_NODE_TEST} ${CMAKE_CURRENT_SOURCE_DIR}/web/cues.test.mjs)
# docs/ARCHITECTURE.md names files that exist; no doc points outside the repository (issue 20).
add_test(NAME node_docs_architecture
         COMMAND ${EGOEXO_NODE_TEST} ${CMAKE_CURRENT_SOURCE_DIR}/docs/architecture.test.mjs)
# The README's keys and URL parameters tables name what the page does (issue 23).
add_test(NAME node_docs_page COMMAND ${EGOEXO_NODE_TEST} ${CMAKE_CURRENT_SOURCE_DIR}/docs/page.test.mjs)
# Each Node test file is one ctest test; they start their own egoexo-server on a free port.
foreach(name integration/server integration/sessions integration/protocol integration/slam integration/ground integration/input integration/telemetry integration/record integration/mcap integration/security integration/backends integration/live e2e/page e2e/page_more e2e/page_pip e2e/page_replay e2e/page_link e2e/page_instruments)
  string(REPLACE "/" "_" test_name "${name}")
  add_test(NAME node_${test_name}
           COMMAND ${EGOEXO_NODE_TEST} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.test.mjs)
  set_tests_properties(node_${test_name} PROPERTIES
    ENVIRONMENT "EGOEXO_SERVER=$<TARGET_FILE:egoexo-server>;EGOEXO_SIM=$<TARGET_FILE:egoexo-sim>;EGOEXO_EXPORT=$<TARGET_FILE:egoexo-export>;EGOEXO_TEST_OUTPUT=${CMAKE_BINARY_DIR}/test-output"
    TIMEOUT 300 RUN_SERIAL TRUE)
endforeach()
# A smoke run of the benchmark so that it cannot rot (times are not asserted).
add_test(NAME bench_render_smoke COMMAND bench_render --benchmark_filter=BM_Render/w:640/h:480/threads:1 --benchmark_min_time=0.01)
add_test(NAME bench_backends_smoke COMMAND bench_backends --threads 1 --benchmark_filter=BM_Orbit/egl:./tris:50000/w:640 --benchmark_min_time=0.01)
add_test(NAME bench_slam_smoke COMMAND bench_slam --benchmark_filter=BM_GapBridgeLocate --benchmark_min_time=0.01)
add_test(NAME bench_record_smoke COMMAND bench_record --benchmark_min_time=0.01)

# SLAM accuracy against ground truth: synthetic dives and the real sequences in ../shared/data.
egoexo_test(slam_accuracy_test SOURCES slam/slam_accuracy_test.cc LIBS egoexo_slam egoexo_sim)

# egoexo-slam's errors name the file and the problem.
set(EGOEXO_DATA ${PROJECT_SOURCE_DIR}/../shared/data)
add_test(NAME egoexo_slam_size_mismatch COMMAND egoexo-slam --images ${EGOEXO_DATA}/kitti-odometry-00-f0-90/rgb.txt
         --calib ${EGOEXO_DATA}/subvo/calibration_estimated.yaml --out ${CMAKE_BINARY_DIR}/test-output/x.txt --quiet)
set_tests_properties(egoexo_slam_size_mismatch PROPERTIES WILL_FAIL FALSE
  PASS_REGULAR_EXPRESSION "1241x376 but calibration .*calibration_estimated.yaml says 1280x720")
add_test(NAME egoexo_slam_missing_calib COMMAND egoexo-slam --images ${EGOEXO_DATA}/kitti-odometry-00-f0-90/rgb.txt
         --calib ${CMAKE_BINARY_DIR}/no-such-calib.yaml --out ${CMAKE_BINARY_DIR}/test-output/x.txt)
set_tests_properties(egoexo_slam_missing_calib PROPERTIES PASS_REGULAR_EXPRESSION "no-such-calib.yaml")
add_test(NAME egoexo_slam_empty_folder COMMAND egoexo-slam --images ${CMAKE_CURRENT_SOURCE_DIR}/slam
         --fps 10 --calib ${EGOEXO_DATA}/kitti-odometry-00-f0-90/calib.yaml --out ${CMAKE_BINARY_DIR}/test-output/x.txt)
set_tests_properties(egoexo_slam_empty_folder PROPERTIES PASS_REGULAR_EXPRESSION "tests/slam.* has no .*images")

# Live mode in real time: alone, since it measures a real-time pipeline on the two cores.
add_executable(slam_live_test slam/slam_live_test.cc)
target_link_libraries(slam_live_test PRIVATE egoexo_slam egoexo_sim GTest::gtest GTest::gtest_main)
gtest_discover_tests(slam_live_test DISCOVERY_TIMEOUT 60 PROPERTIES RUN_SERIAL TRUE)

# The EOB reprojection evaluation runs (a short dive; the full one is in docs/EOB_REPROJECTION.md).
add_test(NAME egoexo_eob_eval_smoke COMMAND egoexo-eob-eval --frames 90 --out ${CMAKE_BINARY_DIR}/test-output/eob.csv)
set_tests_properties(egoexo_eob_eval_smoke PROPERTIES PASS_REGULAR_EXPRESSION "\\| 20 \\| [1-9][0-9]* \\|")
add_test(NAME egoexo_slam_unreadable_frame COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/slam/unreadable_frame.sh
         $<TARGET_FILE:egoexo-slam> ${EGOEXO_DATA}/kitti-odometry-00-f0-90 ${CMAKE_BINARY_DIR}/test-output/unreadable)
add_test(NAME egoexo_slam_folder_needs_fps COMMAND egoexo-slam --images ${EGOEXO_DATA}/euroc-v101-micro/cam0/data
         --calib ${CMAKE_CURRENT_SOURCE_DIR}/slam/calib_without_fps.yaml --out ${CMAKE_BINARY_DIR}/test-output/x.txt)
set_tests_properties(egoexo_slam_folder_needs_fps PROPERTIES PASS_REGULAR_EXPRESSION "give --fps F, or Camera.fps")

# The SLAM tools' per-map output and per-stretch evaluation (issue 4).
add_test(NAME node_slam_tools
         COMMAND ${EGOEXO_NODE_TEST} ${CMAKE_CURRENT_SOURCE_DIR}/slam/slam_tools.test.mjs)
set_tests_properties(node_slam_tools PROPERTIES
  ENVIRONMENT "EGOEXO_BIN=${CMAKE_BINARY_DIR}/bin;EGOEXO_TEST_OUTPUT=${CMAKE_BINARY_DIR}/test-output"
  TIMEOUT 300)

# The ground pipeline against the synthetic ground truth, through egoexo-ground (issue 6).
add_test(NAME node_ground_tool
         COMMAND ${EGOEXO_NODE_TEST} ${CMAKE_CURRENT_SOURCE_DIR}/ground/ground_tool.test.mjs)
set_tests_properties(node_ground_tool PROPERTIES
  ENVIRONMENT "EGOEXO_GROUND=$<TARGET_FILE:egoexo-ground>;EGOEXO_TEST_OUTPUT=${CMAKE_BINARY_DIR}/test-output"
  TIMEOUT 600)

# The MAVLink decoder against an independent reader on the real ArduSub logs (issue 21).
add_test(NAME node_telemetry_tlog
         COMMAND ${EGOEXO_NODE_TEST} ${CMAKE_CURRENT_SOURCE_DIR}/telemetry/tlog.test.mjs)
set_tests_properties(node_telemetry_tlog PROPERTIES
  ENVIRONMENT "EGOEXO_BIN=${CMAKE_BINARY_DIR}/bin;EGOEXO_TEST_OUTPUT=${CMAKE_BINARY_DIR}/test-output"
  TIMEOUT 120)

# Fuzz targets (issue 21): with clang and -DEGOEXO_LIBFUZZER=ON, libFuzzer binaries; otherwise
# linked with the deterministic mutation driver and run by ctest on the real logs' frames.
option(EGOEXO_LIBFUZZER "Build the fuzz targets for libFuzzer (clang only)" OFF)
# egoexo_fuzz(NAME [SANITIZED LIB] [LIBS ...] RUNS N [SEEDS file ...]): tests/fuzz/NAME.cc as a
# libFuzzer binary, or with the driver and a ctest NAME_smoke of N mutated runs over the seed
# files. SANITIZED: LIB's own sources are compiled into the target under AddressSanitizer and
# UndefinedBehaviorSanitizer (GCC has both), so that the parser itself is checked, not only the
# harness; a report ends the run with an error (issue 22: fuzzing in CI under ASan/UBSan).
function(egoexo_fuzz name)
  cmake_parse_arguments(F "" "RUNS;SANITIZED" "LIBS;SEEDS;SANITIZED_SOURCES" ${ARGN})
  add_executable(${name} fuzz/${name}.cc $<$<NOT:$<BOOL:${EGOEXO_LIBFUZZER}>>:fuzz/fuzz_driver.cc>)
  target_link_libraries(${name} PRIVATE ${F_LIBS})
  set(sanitizers address,undefined)
  if(EGOEXO_LIBFUZZER)
    set(sanitizers fuzzer,${sanitizers})
  endif()
  # SANITIZED_SOURCES: single files (a reader inside a large library) compiled into the target
  # under the sanitizers; their definitions win over the library's copies at link time.
  if(F_SANITIZED_SOURCES)
    list(TRANSFORM F_SANITIZED_SOURCES PREPEND ${PROJECT_SOURCE_DIR}/)
    target_sources(${name} PRIVATE ${F_SANITIZED_SOURCES})
  endif()
  if(F_SANITIZED OR F_SANITIZED_SOURCES OR EGOEXO_LIBFUZZER)
    target_compile_options(${name} PRIVATE -fsanitize=${sanitizers} -fno-sanitize-recover=undefined
                           -fno-omit-frame-pointer)
    target_link_options(${name} PRIVATE -fsanitize=${sanitizers})
  endif()
  if(F_SANITIZED)
    get_target_property(sources ${F_SANITIZED} SOURCES)
    get_target_property(dir ${F_SANITIZED} SOURCE_DIR)
    list(TRANSFORM sources PREPEND ${dir}/)
    target_sources(${name} PRIVATE ${sources})
    target_include_directories(${name} PRIVATE
                               $<TARGET_PROPERTY:${F_SANITIZED},INCLUDE_DIRECTORIES>)
    target_link_libraries(${name} PRIVATE $<TARGET_PROPERTY:${F_SANITIZED},LINK_LIBRARIES>)
  endif()
  if(NOT EGOEXO_LIBFUZZER)
    add_test(NAME ${name}_smoke COMMAND ${name} --runs ${F_RUNS} ${F_SEEDS})
    # LeakSanitizer needs ptrace, which containers often refuse; leaks are not what this hunts.
    set_tests_properties(${name}_smoke PROPERTIES ENVIRONMENT
                         "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1;UBSAN_OPTIONS=print_stacktrace=1")
  endif()
endfunction()
egoexo_fuzz(fuzz_mavlink SANITIZED egoexo_telemetry RUNS 300000
            SEEDS ${EGOEXO_DATA}/ardusub-tlog/small.tlog
                  ${EGOEXO_DATA}/ardusub-tlog/static-2023-04-18.tlog)
# Issue 22: what clients send (messages, seeded with the protocol's examples), and recordings
# (the reader under the sanitizers; the rest of the server library as it is).
file(GLOB message_examples ${PROJECT_SOURCE_DIR}/proto/examples/valid/*.json
     ${PROJECT_SOURCE_DIR}/proto/examples/invalid/*.json)
egoexo_fuzz(fuzz_messages SANITIZED egoexo_proto RUNS 300000 SEEDS ${message_examples})
egoexo_fuzz(fuzz_recording LIBS egoexo_server_lib RUNS 20000
            SANITIZED_SOURCES server/src/recording.cc common/src/files.cc)
# MCAP replay (issue 25): the reader and the channel conventions under the sanitizers.
egoexo_fuzz(fuzz_mcap LIBS egoexo_server_lib RUNS 20000
            SANITIZED_SOURCES server/src/mcap_reader.cc server/src/mcap_recording.cc)
# The files named at start: --config, --calib, a TUM trajectory.
egoexo_fuzz(fuzz_files LIBS egoexo_server_lib egoexo_slam RUNS 20000
            SANITIZED_SOURCES server/src/config_file.cc slam/src/calibration.cc
                              slam/src/trajectory.cc)
