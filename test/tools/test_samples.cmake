# ctest: the verify_pair, tutorial and video samples on opencv-doc images, checked on what they
# print and write.
#   cmake -DBIN=<dir with the samples> -DDATA=<opencv-doc data> -DWORK=<scratch> -P this
include("${CMAKE_CURRENT_LIST_DIR}/common.cmake")
recog3d_tool_test_setup(leuvenA.jpg leuvenB.jpg box.png box_in_scene.png Megamind.avi)

file(REMOVE_RECURSE "${WORK}")
file(MAKE_DIRECTORY "${WORK}")

function(run outvar)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  message("${out}")
  set(${outvar} "${out}" PARENT_SCOPE)
endfunction()

function(expect text regex)
  if(NOT text MATCHES "${regex}")
    message(FATAL_ERROR "expected output matching '${regex}'")
  endif()
endfunction()

# Two facades of a Leuven street (an iPhone 6 pair): a second plane, a consistent pair, a pose.
run(out "${BIN}/example_recog3d_verify_pair" --focal=605 --out=${WORK}/leuven.png
    ${DATA}/leuvenA.jpg ${DATA}/leuvenB.jpg)
expect("${out}" "two-plane check: consistent, Eq. 7 error 0\\.0")
expect("${out}" "rotation: [0-9.]+ deg about")
expect("${out}" "H2 inliers: [1-9][0-9]*")
if(NOT EXISTS "${WORK}/leuven.png")
  message(FATAL_ERROR "leuven.png missing")
endif()
# One planar box face: H1 only, and the picture without epipolar lines.
run(out "${BIN}/example_recog3d_verify_pair" --out=${WORK}/box.png ${DATA}/box.png ${DATA}/box_in_scene.png)
expect("${out}" "H1 inliers: [1-9][0-9]+ ")
expect("${out}" "no second plane consistent with H1 was found")
# Bad input is an error message and exit code 1, not a crash.
execute_process(COMMAND "${BIN}/example_recog3d_verify_pair" ${WORK}/missing.png ${DATA}/box.png
                RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
if(NOT rc EQUAL 1 OR NOT err MATCHES "cannot read")
  message(FATAL_ERROR "verify_pair on a missing image: exit ${rc}, '${err}'")
endif()

# Options as --key value and as --key=value give the same run; an unknown option or a key
# without its value is an error message and exit code 1.
run(out "${BIN}/example_recog3d_recognize" --method lowe --json ${WORK}/forms.json ${DATA}/box.png ${DATA}/box_in_scene.png)
expect("${out}" "box  view 0  inliers [1-9][0-9]+\n  score [0-9.]+ \\(Lowe's log10 odds\\)")
file(READ "${WORK}/forms.json" spaced)
run(out2 "${BIN}/example_recog3d_recognize" --method=lowe --json=${WORK}/forms.json ${DATA}/box.png ${DATA}/box_in_scene.png)
file(READ "${WORK}/forms.json" equals)
if(NOT out STREQUAL out2 OR NOT spaced STREQUAL equals OR NOT spaced MATCHES "\"label\": \"box\"")
  message(FATAL_ERROR "--key value and --key=value differ:\n${out}\n${out2}")
endif()
# A model saved with --save and queried with --model gives the same detections as the run that trained it.
run(out "${BIN}/example_recog3d_recognize" --save=${WORK}/model.yml.gz --json=${WORK}/trained.json
    ${DATA}/box.png ${DATA}/box_in_scene.png)
expect("${out}" "saved the model to")
run(out "${BIN}/example_recog3d_recognize" --model=${WORK}/model.yml.gz --json=${WORK}/loaded.json
    --out=${WORK}/loaded ${DATA}/box_in_scene.png)
file(READ "${WORK}/trained.json" trained)
file(READ "${WORK}/loaded.json" loaded)
string(JSON t GET "${trained}" queries 0 detections 0 transform)
string(JSON l GET "${loaded}" queries 0 detections 0 transform)
if(NOT t STREQUAL l OR NOT EXISTS "${WORK}/loaded/box_in_scene_0.png")
  message(FATAL_ERROR "--model: transform ${l} (trained: ${t}), or no picture")
endif()
execute_process(COMMAND "${BIN}/example_recog3d_recognize" --model=${WORK}/missing.yml
                        ${DATA}/box_in_scene.png RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
if(NOT rc EQUAL 1 OR NOT err MATCHES "missing.yml")
  message(FATAL_ERROR "--model of a missing file: exit ${rc}, '${err}'")
endif()
foreach(bad "--bogus;1" "--json")
  execute_process(COMMAND "${BIN}/example_recog3d_recognize" ${DATA}/box.png ${DATA}/box_in_scene.png ${bad}
                  RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
  if(NOT rc EQUAL 1 OR NOT err MATCHES "(unknown option --bogus|option --json needs a value) \\(see --help\\)")
    message(FATAL_ERROR "recognize ${bad}: exit ${rc}, '${err}'")
  endif()
endforeach()

# --out names a folder that does not exist yet: it is created, and every file reported is there.
run(out "${BIN}/example_recog3d_recognize" --out=${WORK}/new/nested ${DATA}/box.png ${DATA}/box_in_scene.png)
string(REGEX MATCHALL "wrote [^\n]+" written "${out}")
if(NOT written)
  message(FATAL_ERROR "recognize --out: nothing reported written")
endif()
foreach(w IN LISTS written)
  string(REPLACE "wrote " "" path "${w}")
  string(STRIP "${path}" path)
  if(NOT EXISTS "${path}")
    message(FATAL_ERROR "recognize reported ${path}, which does not exist")
  endif()
endforeach()
# A JSON path in a folder that cannot be made is an error, not a report.
execute_process(COMMAND "${BIN}/example_recog3d_recognize" --json=/proc/recog3d/d.json ${DATA}/box.png
                ${DATA}/box_in_scene.png RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 1 OR NOT err MATCHES "cannot write /proc/recog3d/d.json" OR out MATCHES "wrote /proc")
  message(FATAL_ERROR "recognize --json into /proc: exit ${rc}, '${err}'")
endif()

# The tutorial's code (doc/tutorial.markdown quotes it), checked on properties, not on its own
# earlier output: the box is accepted on a large support; the street is 3D-verified on a
# second plane of real support with an Eq. 7 error within the default maxError (0.03); the
# ROC example is arithmetic on the paper's points: slope 3 x 2 / 1 = 6 is steeper than the
# hull edge after (0, 0.52) (0.22 / 0.09 = 2.4), so that vertex, "extension" at 2, is optimal.
run(out "${BIN}/example_recog3d_tutorial" ${DATA})
if(NOT out MATCHES "box: ([0-9]+) inliers, [0-9.]+% of the view's keypoints, decision 1\n")
  message(FATAL_ERROR "tutorial: the box is not accepted")
endif()
if(CMAKE_MATCH_1 LESS 40)
  message(FATAL_ERROR "tutorial: the box has ${CMAKE_MATCH_1} inliers")
endif()
if(NOT out MATCHES "3D-verified: ([0-9]+) \\+ ([0-9]+) inliers on two planes, Eq. 7 error ([0-9.e+-]+)")
  message(FATAL_ERROR "tutorial: the street is not 3D-verified")
endif()
if(CMAKE_MATCH_2 LESS 10 OR CMAKE_MATCH_3 GREATER 0.03)
  message(FATAL_ERROR "tutorial: second plane of ${CMAKE_MATCH_2} inliers, Eq. 7 error ${CMAKE_MATCH_3}")
endif()
expect("${out}" "rotation [0-9.]+ deg, translation direction")
expect("${out}" "slope 6: use extension at threshold 2 \\(FPR 0, TPR 0.52\\)")

# The video loop, trained on a region of frame 200 (a face), over frames 196-203: the face
# appears at frame 200 (the shot starts there) and is found in every frame from then on.
run(out "${BIN}/example_recog3d_video" --video=${DATA}/Megamind.avi --roi=240,120,300,260 --train-frame=200
    --start=196 --max-frames=8 --out=${WORK}/megamind.avi)
foreach(n 196 197 198 199)
  expect("${out}" "frame ${n}: [0-9.]+ ms, 0 detection")
endforeach()
foreach(n 200 201 202 203)
  expect("${out}" "frame ${n}: [0-9.]+ ms, 1 detection\\(s\\) \\[object")
endforeach()
expect("${out}" "8 frames, 4 with a detection; time per frame: median [0-9.]+ ms")
file(SIZE "${WORK}/megamind.avi" size)
if(size LESS 10000)
  message(FATAL_ERROR "megamind.avi is only ${size} bytes")
endif()
