# Thin example executables: one per examples/<name>.cpp, binding pfollow to OpenCV and drivers.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio video)
file(GLOB pfollow_example_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src IN LISTS pfollow_example_sources)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE pfollow::opencv opencv_imgcodecs opencv_videoio)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  pfollow_project_warnings(${name})
endforeach()
target_link_libraries(track_video PRIVATE opencv_video)  # cv::meanShift, cv::CamShift baselines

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
    pfollow_cli_test(rgbd_follower_real_source 2 "not built in this version" ${rf} --source kinect)
    pfollow_cli_test(rgbd_follower_missing_recording 2 "cannot open" ${rf} --source recorded:/nonexistent/pfollow)
    pfollow_cli_test(rgbd_follower_bad_scenario 2 "unknown scenario foo" ${rf} scenario foo)
    pfollow_cli_test(rgbd_follower_bad_resolution 2 "" ${rf} --resolution 1x1)
    pfollow_cli_test(rgbd_follower_bad_duration 2 "" ${rf} --duration-s -1)
    pfollow_cli_test(rgbd_follower_sensor_failure 3 "device failure, base stopped: simulated RGB-D sensor"
                     ${rf} --sim-fail sensor@1 --resolution 160x120 --out ${pfollow_cli_out}/rgbd_sensor_fail)
    pfollow_cli_test(rgbd_follower_base_failure 3 "sim base: wheel_speeds: device disconnected"
                     ${rf} --sim-fail base@1 --resolution 160x120 --out ${pfollow_cli_out}/rgbd_base_fail)
  endif()
endif()

if(PFOLLOW_BUILD_TESTS AND TARGET stereo_follower)
  set(sf $<TARGET_FILE:stereo_follower>)
  pfollow_cli_test(stereo_follower_help 0 "usage: stereo_follower" ${sf} --help)
  pfollow_cli_test(stereo_follower_no_command 2 "missing command" ${sf})
  pfollow_cli_test(stereo_follower_bad_command 2 "unknown command 'frobnicate'" ${sf} frobnicate)
  pfollow_cli_test(stereo_follower_scenario_missing 2 "scenario: missing name" ${sf} scenario)
  pfollow_cli_test(stereo_follower_scenario_unknown 2 "scenario: unknown name 'foo'" ${sf} scenario foo)
  pfollow_cli_test(stereo_follower_real_source 2 "--source real: not built in this version" ${sf} follow --source real)
  pfollow_cli_test(stereo_follower_bad_grid 2 "--grid-step: must be an integer" ${sf} follow --grid-step 1)
  pfollow_cli_test(stereo_follower_missing_value 2 "--frames needs a value" ${sf} follow --frames)
  pfollow_cli_test(stereo_follower_bad_option 2 "unknown option --bogus" ${sf} follow --bogus 1)
  pfollow_cli_test(stereo_follower_bad_sim_fail 2 "--sim-fail: expected" ${sf} follow --sim-fail foo@1)
  pfollow_cli_test(stereo_follower_missing_lut 1 "cannot load the left camera's LUT: cannot open"
                   ${sf} follow --lut-dir /nonexistent/pfollow --out ${pfollow_cli_out}/stereo_missing_lut)
  file(MAKE_DIRECTORY ${pfollow_cli_out}/stereo_bad_lut)
  file(WRITE ${pfollow_cli_out}/stereo_bad_lut/lut_left.yaml "x: [\n")
  pfollow_cli_test(stereo_follower_malformed_lut 1 "cannot load the left camera's LUT: malformed"
                   ${sf} follow --lut-dir ${pfollow_cli_out}/stereo_bad_lut --out ${pfollow_cli_out}/stereo_bad_lut)
  pfollow_cli_test(stereo_follower_calibrate_coarse 0 "" ${sf} calibrate --grid-step 80 --out ${pfollow_cli_out}/stereo_cal)
  pfollow_cli_test(stereo_follower_base_failure 3 "base stopped: device failure: sim base"
                   ${sf} follow --out ${pfollow_cli_out}/stereo_cal --duration-s 3 --sim-fail base@3)
  set_tests_properties(cli:stereo_follower_base_failure PROPERTIES DEPENDS cli:stereo_follower_calibrate_coarse)
endif()
