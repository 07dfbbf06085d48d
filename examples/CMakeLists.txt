# Thin example executables: one per examples/<name>.cpp, binding pfollow to OpenCV and drivers.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio video)
file(GLOB pfollow_example_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src IN LISTS pfollow_example_sources)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE pfollow::opencv opencv_imgcodecs opencv_videoio)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  pfollow_project_warnings(${name})
  list(APPEND pfollow_example_targets ${name})
endforeach()
# eval_reid reads the (not redistributed) development data sets from here unless told otherwise.
if(TARGET eval_reid)
  target_compile_definitions(eval_reid PRIVATE PFOLLOW_EVAL_DEFAULT_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
endif()

# Sample data: next to the binaries in the build tree (data/) and in <prefix>/share/pfollow when
# installed; the binaries find it relative to their own location (PFOLLOW_EXAMPLE_DATA_REL).
configure_file(data/wheel_motor_log.csv ${CMAKE_CURRENT_BINARY_DIR}/data/wheel_motor_log.csv COPYONLY)
set(pfollow_example_data_dir ${CMAKE_INSTALL_DATADIR}/pfollow)
file(RELATIVE_PATH pfollow_example_data_rel ${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}
     ${CMAKE_INSTALL_PREFIX}/${pfollow_example_data_dir})
target_compile_definitions(tune_wheel_pid PRIVATE
                           PFOLLOW_EXAMPLE_DATA_REL="${pfollow_example_data_rel}")
if(PFOLLOW_INSTALL_EXAMPLES)
  install(TARGETS ${pfollow_example_targets} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
          COMPONENT examples)
  install(FILES data/wheel_motor_log.csv DESTINATION ${pfollow_example_data_dir} COMPONENT examples)
endif()
target_link_libraries(track_video PRIVATE opencv_video)  # cv::meanShift, cv::CamShift baselines
# --source freenect: the Kinect v1 through libfreenect (examples/drivers/freenect_rgbd.hpp).
if(PFOLLOW_WITH_FREENECT)
  target_link_libraries(rgbd_follower PRIVATE PkgConfig::LIBFREENECT)
  target_compile_definitions(rgbd_follower PRIVATE PFOLLOW_HAVE_FREENECT=1)
endif()

# Command-line behaviour of the follower binaries: exit codes and messages (tests/cli/expect.cmake).
if(PFOLLOW_BUILD_TESTS)
  set(pfollow_cli_out ${CMAKE_CURRENT_BINARY_DIR}/cli_out)
  function(pfollow_cli_test name rc regex)
    list(JOIN ARGN "|" cmd)
    add_test(NAME cli:${name}
      COMMAND ${CMAKE_COMMAND} "-DCMD=${cmd}" -DEXPECT_RC=${rc} "-DEXPECT_REGEX=${regex}"
              -P ${PROJECT_SOURCE_DIR}/tests/cli/expect.cmake)
    set_tests_properties(cli:${name} PROPERTIES LABELS cli)
  endfunction()
  if(TARGET rgbd_follower)
    set(rf $<TARGET_FILE:rgbd_follower>)
    pfollow_cli_test(rgbd_follower_help 0 "Usage|usage" ${rf} --help)
    pfollow_cli_test(rgbd_follower_bad_option 2 "unknown option --bogus" ${rf} --bogus)
    pfollow_cli_test(rgbd_follower_bad_seed 2 "--seed: not a non-negative integer: x" ${rf} --seed x)
    pfollow_cli_test(rgbd_follower_unknown_source 2 "--source: must be sim, recorded:DIR or freenect\\[:N\\]: kinect"
                     ${rf} --source kinect)
    pfollow_cli_test(rgbd_follower_example_config 1 "ended during Get Sample"
                     ${rf} --config ${PROJECT_SOURCE_DIR}/examples/config/rgbd_follower.yaml --duration-s 0.2
                     --resolution 160x120 --out ${pfollow_cli_out}/rgbd_example_config)
    pfollow_cli_test(rgbd_follower_freenect_needs_rig 2 "--rig: needed with --source freenect"
                     ${rf} --source freenect:0)
    pfollow_cli_test(rgbd_follower_freenect_bad_index 2 "--source: freenect:N needs a device number N of 0 to 63: freenect:x"
                     ${rf} --source freenect:x --rig ${PROJECT_SOURCE_DIR}/examples/config/rig.yaml)
    pfollow_cli_test(rgbd_follower_base_needs_freenect 2 "--base: drives a real base: needs --source freenect: /dev/ttyACM0"
                     ${rf} --base /dev/ttyACM0)
    pfollow_cli_test(rgbd_follower_missing_rig 2 "rig file /nonexistent/rig.yaml: cannot open"
                     ${rf} check --rig /nonexistent/rig.yaml --out ${pfollow_cli_out}/rgbd_missing_rig)
    file(READ ${PROJECT_SOURCE_DIR}/examples/config/rig.yaml pfollow_rig_text)
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/examples/config/rig.yaml)
    string(REPLACE "  watchdog_ms: 500" "" pfollow_rig_text "${pfollow_rig_text}")
    file(WRITE ${pfollow_cli_out}/rig_no_watchdog.yaml "${pfollow_rig_text}")
    file(READ ${PROJECT_SOURCE_DIR}/examples/config/rig.yaml pfollow_rig_text)
    string(REPLACE "pitch_deg: 0.0" "pitch_deg: 120" pfollow_rig_text "${pfollow_rig_text}")
    file(WRITE ${pfollow_cli_out}/rig_bad_pitch.yaml "${pfollow_rig_text}")
    pfollow_cli_test(rgbd_follower_rig_bad_value 2 "rig file .*rig_bad_pitch.yaml: sensor.pitch_deg must be a number in \\[-90"
                     ${rf} check --rig ${pfollow_cli_out}/rig_bad_pitch.yaml --out ${pfollow_cli_out}/rgbd_rig_value)
    pfollow_cli_test(rgbd_follower_rig_missing_field 2 "rig file .*rig_no_watchdog.yaml: missing field base.watchdog_ms"
                     ${rf} check --rig ${pfollow_cli_out}/rig_no_watchdog.yaml --out ${pfollow_cli_out}/rgbd_rig_field)
    pfollow_cli_test(rgbd_follower_missing_recording 2 "cannot open" ${rf} --source recorded:/nonexistent/pfollow)
    pfollow_cli_test(rgbd_follower_bad_scenario 2 "scenario: unknown NAME 'foo'" ${rf} scenario foo)
    pfollow_cli_test(rgbd_follower_bad_resolution 2 "" ${rf} --resolution 1x1)
    pfollow_cli_test(rgbd_follower_bad_duration 2 "" ${rf} --duration-s -1)
    pfollow_cli_test(rgbd_follower_inline_value 1 "ended during Get Sample"
                     ${rf} --seed=5 --duration-s=0.3 --resolution=160x120 --out=${pfollow_cli_out}/rgbd_inline)
    pfollow_cli_test(rgbd_follower_option_not_for_command 2 "--stdin does not apply to 'scenario'"
                     ${rf} scenario follow-rgbd --stdin)
    pfollow_cli_test(rgbd_follower_value_is_option 2 "--out needs a value \\(DIR\\), got --help" ${rf} --out --help)
    pfollow_cli_test(rgbd_follower_unwritable_out 2 "--out /proc/pfollow: cannot create the folder"
                     ${rf} --out /proc/pfollow)
    pfollow_cli_test(rgbd_follower_command_help 0 "usage: rgbd_follower scenario" ${rf} scenario --help)
    file(WRITE ${pfollow_cli_out}/bad_key.yaml "%YAML:1.0\nseed: 3\nbogus: 1\n")
    pfollow_cli_test(rgbd_follower_config_unknown_key 2 "unknown key 'bogus'"
                     ${rf} --config ${pfollow_cli_out}/bad_key.yaml)
    pfollow_cli_test(rgbd_follower_config_missing 2 "--config /nonexistent/pfollow.yaml: cannot open"
                     ${rf} --config /nonexistent/pfollow.yaml)
    pfollow_cli_test(rgbd_follower_sigterm 130 "interrupted \\(Ctrl-C or SIGTERM\\): base stopped"
                     timeout --preserve-status -s TERM 3 ${rf} --stdin --resolution 160x120 --out ${pfollow_cli_out}/rgbd_term)
    pfollow_cli_test(rgbd_follower_sensor_failure 3 "device failure, base stopped: simulated RGB-D sensor"
                     ${rf} --sim-fail sensor@1 --resolution 160x120 --out ${pfollow_cli_out}/rgbd_sensor_fail)
    pfollow_cli_test(rgbd_follower_base_failure 3 "sim base: wheel_speeds: device disconnected"
                     ${rf} --sim-fail base@1 --resolution 160x120 --out ${pfollow_cli_out}/rgbd_base_fail)
  endif()
endif()

if(PFOLLOW_BUILD_TESTS AND TARGET tune_wheel_pid)
  set(tw $<TARGET_FILE:tune_wheel_pid>)
  set(twd ${PROJECT_SOURCE_DIR}/tests/cli/data)
  pfollow_cli_test(tune_wheel_pid_help 0 "usage: tune_wheel_pid" ${tw} --help)
  pfollow_cli_test(tune_wheel_pid_default_log 0 "wheel_motor_log.csv, 200 samples.*fit 93.1 %.*SimcPi"
                   ${tw} --out ${pfollow_cli_out}/tune_default)
  pfollow_cli_test(tune_wheel_pid_equals_form 0 "tau_c 0.500 s" ${tw} --tau-c=0.5 --out=${pfollow_cli_out}/tune_eq)
  pfollow_cli_test(tune_wheel_pid_seed_alone 2 "--seed applies only to --make-sample" ${tw} --seed 3)
  pfollow_cli_test(tune_wheel_pid_out_with_sample 2 "--out does not apply to --make-sample"
                   ${tw} --make-sample ${pfollow_cli_out}/tune_sample.csv --out x)
  pfollow_cli_test(tune_wheel_pid_bad_number 2 "--na: needs a number in \\[0, 16\\]: 20" ${tw} --na 20)
  pfollow_cli_test(tune_wheel_pid_unknown 2 "unknown option --bogus" ${tw} --bogus)
  pfollow_cli_test(tune_wheel_pid_missing_log 2 "cannot open" ${tw} --log /nonexistent/pfollow.csv)
  pfollow_cli_test(tune_wheel_pid_poor_fit 3 "FOPDT fit 1.3.* % is below --min-fit 50 %"
                   ${tw} --log ${twd}/noise_log.csv --out ${pfollow_cli_out}/tune_noise)
  pfollow_cli_test(tune_wheel_pid_reverse 0 "reverse action: K < 0.*PidAction::Reverse.*SimcPi +1.785"
                   ${tw} --log ${twd}/reverse_log.csv --out ${pfollow_cli_out}/tune_reverse)
endif()

if(PFOLLOW_BUILD_TESTS AND TARGET stereo_follower)
  set(sf $<TARGET_FILE:stereo_follower>)
  pfollow_cli_test(stereo_follower_help 0 "usage: stereo_follower" ${sf} --help)
  pfollow_cli_test(stereo_follower_no_command 2 "missing command" ${sf})
  pfollow_cli_test(stereo_follower_bad_command 2 "unknown command 'frobnicate'" ${sf} frobnicate)
  pfollow_cli_test(stereo_follower_scenario_missing 2 "scenario: missing NAME" ${sf} scenario)
  pfollow_cli_test(stereo_follower_scenario_unknown 2 "scenario: unknown NAME 'foo'" ${sf} scenario foo)
  pfollow_cli_test(stereo_follower_real_source 2 "--source: must be one of sim, hw: real" ${sf} follow --source real)
  pfollow_cli_test(stereo_follower_bad_grid 2 "--grid-step: must be an integer" ${sf} calibrate --grid-step 1)
  pfollow_cli_test(stereo_follower_missing_value 2 "--frames needs a value" ${sf} follow --frames)
  pfollow_cli_test(stereo_follower_bad_option 2 "unknown option --bogus" ${sf} follow --bogus 1)
  pfollow_cli_test(stereo_follower_bad_sim_fail 2 "--sim-fail: expected" ${sf} follow --sim-fail foo@1)
  pfollow_cli_test(stereo_follower_missing_lut 1 "cannot load the left camera's LUT: CannotOpen: cannot open"
                   ${sf} follow --lut-dir /nonexistent/pfollow --out ${pfollow_cli_out}/stereo_missing_lut)
  file(MAKE_DIRECTORY ${pfollow_cli_out}/stereo_bad_lut)
  file(WRITE ${pfollow_cli_out}/stereo_bad_lut/lut_left.yaml "x: [\n")
  pfollow_cli_test(stereo_follower_malformed_lut 1 "cannot load the left camera's LUT: Malformed: "
                   ${sf} follow --lut-dir ${pfollow_cli_out}/stereo_bad_lut --out ${pfollow_cli_out}/stereo_bad_lut)
  pfollow_cli_test(stereo_follower_command_help 0 "usage: stereo_follower follow" ${sf} follow --help)
  pfollow_cli_test(stereo_follower_not_for_command 2 "--sim-fail does not apply to 'scenario'"
                   ${sf} scenario lut --sim-fail base@1)
  pfollow_cli_test(stereo_follower_example_config 0 "LUT saved to"
                   ${sf} scenario lut --grid-step 200 --config ${PROJECT_SOURCE_DIR}/examples/config/stereo_follower.yaml --out ${pfollow_cli_out}/stereo_config)
  add_test(NAME cli:stereo_follower_swap_luts_setup
    COMMAND ${CMAKE_COMMAND} -DFROM=${pfollow_cli_out}/stereo_cal -DTO=${pfollow_cli_out}/stereo_swapped
            -P ${PROJECT_SOURCE_DIR}/tests/cli/swap_luts.cmake)
  set_tests_properties(cli:stereo_follower_swap_luts_setup PROPERTIES LABELS cli
                       DEPENDS cli:stereo_follower_calibrate_coarse)
  pfollow_cli_test(stereo_follower_swapped_luts 1 "camera_name' is 'right camera', expected 'left camera'"
                   ${sf} follow --lut-dir ${pfollow_cli_out}/stereo_swapped --out ${pfollow_cli_out}/stereo_swapped)
  set_tests_properties(cli:stereo_follower_swapped_luts PROPERTIES DEPENDS cli:stereo_follower_swap_luts_setup)
  pfollow_cli_test(stereo_follower_calibrate_coarse 0 "" ${sf} calibrate --grid-step 80 --out ${pfollow_cli_out}/stereo_cal)
  pfollow_cli_test(stereo_follower_base_failure 3 "base stopped: device failure: sim base"
                   ${sf} follow --out ${pfollow_cli_out}/stereo_cal --duration-s 3 --sim-fail base@3)
  set_tests_properties(cli:stereo_follower_base_failure PROPERTIES DEPENDS cli:stereo_follower_calibrate_coarse)
endif()

if(PFOLLOW_BUILD_TESTS AND TARGET minimal_follower)
  pfollow_cli_test(minimal_follower_runs 0 "Following Following" $<TARGET_FILE:minimal_follower>)
endif()

# Packaging: the installed example binaries exist, run --help and find their sample data.
if(PFOLLOW_BUILD_TESTS AND PFOLLOW_INSTALL_EXAMPLES)
  add_test(NAME package:examples
    COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DBUILD_DIR=${PROJECT_BINARY_DIR}
            -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/package_examples -DMODE=examples
            "-DEXAMPLES=${pfollow_example_targets}"
            -P ${PROJECT_SOURCE_DIR}/tests/package/run_consumer.cmake)
  set_tests_properties(package:examples PROPERTIES LABELS package)
endif()

# rgbd_follower on the real-robot drivers without the robot: --source freenect on fakenect and
# --base on the base emulator's pseudo-terminal (tests/cli/rgbd_follower_freenect.cpp).
if(PFOLLOW_BUILD_TESTS AND TARGET rgbd_follower AND PFOLLOW_WITH_FREENECT)
  find_package(Catch2 2 REQUIRED)
  include(Catch)
  add_executable(test_rgbd_follower_freenect ${PROJECT_SOURCE_DIR}/tests/cli/rgbd_follower_freenect.cpp)
  target_link_libraries(test_rgbd_follower_freenect PRIVATE pfollow_test_main pfollow::opencv
                        opencv_imgcodecs Catch2::Catch2)
  target_include_directories(test_rgbd_follower_freenect PRIVATE ${PROJECT_SOURCE_DIR}/tests
                             ${CMAKE_CURRENT_SOURCE_DIR} ${LIBFREENECT_INCLUDE_DIRS})
  target_compile_definitions(test_rgbd_follower_freenect PRIVATE
    PFOLLOW_RGBD_FOLLOWER="$<TARGET_FILE:rgbd_follower>"
    PFOLLOW_FAKENECT_DIR="${PFOLLOW_FAKENECT_DIR}" PFOLLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(test_rgbd_follower_freenect rgbd_follower)
  pfollow_project_warnings(test_rgbd_follower_freenect)
  catch_discover_tests(test_rgbd_follower_freenect TEST_PREFIX "cli:rgbd_follower_freenect:"
                       DISCOVERY_MODE PRE_TEST PROPERTIES LABELS cli)
endif()
