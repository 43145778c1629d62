# Stages the Unity package: the package's files from SOURCE (everything outside hidden folders and folders ending
# in ~, except the shipped Samples~ and Documentation~), the native library LIBRARY as Plugins/PLATFORM/libimucap.so
# with the .meta files from PLUGINS (Unity's import settings: which editor and player load it), into OUT; then the
# tarball TARBALL holding OUT as package/ (the layout of `npm pack`, which Unity's "Add package from tarball" reads).
foreach(var SOURCE PLUGINS LIBRARY PLATFORM OUT TARBALL)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "stage_package.cmake: -D${var}= is required")
  endif()
endforeach()

file(REMOVE_RECURSE ${OUT})
file(MAKE_DIRECTORY ${OUT})
file(GLOB_RECURSE files RELATIVE ${SOURCE} ${SOURCE}/*)
foreach(file IN LISTS files)
  # Unity ignores hidden entries and folders ending in ~; of those, the package ships only the sample and the
  # documentation (Unity reads them from there).
  if(file MATCHES "(^|/)\\." OR (file MATCHES "~/" AND NOT file MATCHES "^(Samples~|Documentation~)/"))
    continue()
  endif()
  get_filename_component(dir ${file} DIRECTORY)
  file(COPY ${SOURCE}/${file} DESTINATION ${OUT}/${dir})
endforeach()

# The plugin folders' and the library's .meta files, then the library itself (the real file, not the symlink).
file(COPY ${PLUGINS} DESTINATION ${OUT})
file(COPY ${PLUGINS}.meta DESTINATION ${OUT})
file(COPY_FILE ${LIBRARY} ${OUT}/Plugins/${PLATFORM}/libimucap.so)
if(NOT EXISTS ${OUT}/Plugins/${PLATFORM}/libimucap.so.meta)
  message(FATAL_ERROR "stage_package.cmake: no import settings ${PLUGINS}/${PLATFORM}/libimucap.so.meta")
endif()

# npm pack's layout: one folder named package/. Fixed times so that equal inputs give an equal tarball.
get_filename_component(out_parent ${OUT} DIRECTORY)
get_filename_component(out_name ${OUT} NAME)
if(NOT out_name STREQUAL "package")
  message(FATAL_ERROR "stage_package.cmake: OUT must be a folder named package (npm pack's layout)")
endif()
file(REMOVE ${TARBALL})
execute_process(COMMAND ${CMAKE_COMMAND} -E tar czf ${TARBALL} --format=pax "--mtime=2000-01-01 00:00:00 UTC" package
                WORKING_DIRECTORY ${out_parent} RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  file(REMOVE ${TARBALL})
  message(FATAL_ERROR "stage_package.cmake: tar failed (${rc})")
endif()
