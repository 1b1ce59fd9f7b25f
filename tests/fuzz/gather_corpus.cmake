# Copies every source file that can seed the parser fuzzer into CORPUS_DIR,
# named after its path so that files of the same name do not collide.
file(GLOB_RECURSE seeds
  ${SOURCE_DIR}/examples/*.plan ${SOURCE_DIR}/examples/*.macro ${SOURCE_DIR}/examples/*.world
  ${SOURCE_DIR}/stdlib_macros/*.macro
  ${SOURCE_DIR}/tests/cases/*.plan ${SOURCE_DIR}/tests/cases/*.macro ${SOURCE_DIR}/tests/cases/*.world
  ${SOURCE_DIR}/tests/bad_inputs/*.plan ${SOURCE_DIR}/tests/bad_inputs/*.macro
  ${SOURCE_DIR}/tests/bad_inputs/*.world
  ${SOURCE_DIR}/../shared/conformance/*.plan ${SOURCE_DIR}/../shared/conformance/*.world)
foreach(seed ${seeds})
  file(RELATIVE_PATH name ${SOURCE_DIR} ${seed})
  string(REGEX REPLACE "[/.]+" "_" name "${name}")
  configure_file(${seed} ${CORPUS_DIR}/${name} COPYONLY)
endforeach()
