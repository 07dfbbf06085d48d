# Builds and runs tests/package/consumer against pfollow, either installed (find_package) or
# as a subdirectory, or installs the example binaries of a build tree and runs them.
# Invoked by CTest with -DSOURCE_DIR -DWORK_DIR -DMODE -DGENERATOR -DCXX; MODE examples takes
# -DBUILD_DIR (the build tree with the examples built) and -DEXAMPLES (names, ;-separated).
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
endfunction()
set(consumer ${SOURCE_DIR}/tests/package/consumer)
set(prefix ${WORK_DIR}/prefix)

if(MODE STREQUAL "examples")
  # cmake --install puts the binaries in bin/ and their sample data where they find it.
  run(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix} --component examples)
  foreach(name IN LISTS EXAMPLES)
    if(NOT EXISTS ${prefix}/bin/${name})
      message(FATAL_ERROR "not installed: ${prefix}/bin/${name}")
    endif()
    run(${prefix}/bin/${name} --help)
  endforeach()
  # The installed tool finds its default log next to itself, from any working directory.
  execute_process(COMMAND ${prefix}/bin/tune_wheel_pid --out ${WORK_DIR}/out
                  WORKING_DIRECTORY ${WORK_DIR} RESULT_VARIABLE rc OUTPUT_VARIABLE out
                  ERROR_VARIABLE err)
  if(NOT rc EQUAL 0 OR NOT EXISTS ${WORK_DIR}/out/tune_wheel_pid.png)
    message(FATAL_ERROR "installed tune_wheel_pid failed (${rc}):\n${out}\n${err}")
  endif()
  message(STATUS "examples installed to ${prefix}/bin and ran")
  return()
endif()

set(common -G ${GENERATOR} -DCMAKE_CXX_COMPILER=${CXX})
if(MODE STREQUAL "find_package")
  run(${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${WORK_DIR}/pfollow-build ${common}
      -DCMAKE_INSTALL_PREFIX=${prefix}
      -DPFOLLOW_BUILD_TESTS=OFF -DPFOLLOW_BUILD_EXAMPLES=OFF -DPFOLLOW_BUILD_BENCHMARKS=OFF)
  run(${CMAKE_COMMAND} --install ${WORK_DIR}/pfollow-build)
  if(NOT EXISTS ${prefix}/share/doc/pfollow/LICENSE)
    message(FATAL_ERROR "LICENSE not installed")
  endif()
  run(${CMAKE_COMMAND} -S ${consumer} -B ${WORK_DIR}/consumer-build ${common}
      -DCMAKE_PREFIX_PATH=${prefix} -DPFOLLOW_CONSUMER_MODE=find_package)

  # A core-only consumer on a machine without OpenCV configures, builds and runs.
  set(core ${WORK_DIR}/core-build)
  run(${CMAKE_COMMAND} -S ${consumer} -B ${core} ${common} -DCMAKE_PREFIX_PATH=${prefix}
      -DCMAKE_DISABLE_FIND_PACKAGE_OpenCV=ON -DPFOLLOW_CONSUMER_CORE_ONLY=ON)
  run(${CMAKE_COMMAND} --build ${core})
  run(${core}/consumer)
  # ... and asking for the opencv component there fails with the reason.
  execute_process(COMMAND ${CMAKE_COMMAND} -S ${consumer} -B ${WORK_DIR}/no-opencv-build ${common}
                          -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_DISABLE_FIND_PACKAGE_OpenCV=ON
                          -DPFOLLOW_CONSUMER_COMPONENTS=opencv
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(rc EQUAL 0 OR NOT "${out}${err}" MATCHES "component opencv \\(pfollow::opencv\\) requested but OpenCV 4")
    message(FATAL_ERROR "COMPONENTS opencv without OpenCV: exit ${rc}, expected a failure naming "
                        "the component\n${out}\n${err}")
  endif()
else()
  run(${CMAKE_COMMAND} -S ${consumer} -B ${WORK_DIR}/consumer-build ${common}
      -DPFOLLOW_SOURCE_DIR=${SOURCE_DIR} -DPFOLLOW_CONSUMER_MODE=add_subdirectory)
endif()
run(${CMAKE_COMMAND} --build ${WORK_DIR}/consumer-build)
run(${WORK_DIR}/consumer-build/consumer)
run(${WORK_DIR}/consumer-build/consumer_opencv)
message(STATUS "consumer (${MODE}) built and ran")
