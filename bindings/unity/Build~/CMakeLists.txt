# The Unity package (bindings/unity, docs/unity.md): the staged package with the native plugin, and its tarball.
# Included from api/c (the tests, in Tests~, likewise). The package's own files are the source tree; this folder and Tests~ are left out of it (Unity
# skips folders ending in ~).
#
# Target unity_package (part of ALL):
#   <build>/bindings/unity/package/        the package with Plugins/Linux/x86_64/libimucap.so and its .meta files:
#                                          install it in Unity from disk (its package.json)
#   <build>/bindings/unity/org.imucap.unity-<version>.tgz
#                                          the same as an npm-pack style tarball (one folder, package/)
set(unity_package_source ${PROJECT_SOURCE_DIR}/bindings/unity)
set(unity_package_dir ${CMAKE_CURRENT_BINARY_DIR}/package)
set(IMUCAP_UNITY_TARBALL ${CMAKE_CURRENT_BINARY_DIR}/org.imucap.unity-${PROJECT_VERSION}.tgz)
set(IMUCAP_UNITY_TARBALL ${IMUCAP_UNITY_TARBALL} PARENT_SCOPE)

if(CMAKE_SYSTEM_NAME STREQUAL "Linux" AND CMAKE_SYSTEM_PROCESSOR STREQUAL "x86_64")
  file(GLOB_RECURSE unity_package_files CONFIGURE_DEPENDS
       ${unity_package_source}/package.json ${unity_package_source}/*.md ${unity_package_source}/*.meta
       ${unity_package_source}/*.cs ${unity_package_source}/*.asmdef)
  add_custom_command(OUTPUT ${IMUCAP_UNITY_TARBALL}
    COMMAND ${CMAKE_COMMAND} -DSOURCE=${unity_package_source} -DPLUGINS=${CMAKE_CURRENT_SOURCE_DIR}/Plugins
            -DLIBRARY=$<TARGET_FILE:imucap> -DPLATFORM=Linux/x86_64 -DOUT=${unity_package_dir}
            -DTARBALL=${IMUCAP_UNITY_TARBALL} -P ${CMAKE_CURRENT_SOURCE_DIR}/stage_package.cmake
    DEPENDS imucap ${unity_package_files} ${CMAKE_CURRENT_SOURCE_DIR}/stage_package.cmake
            ${CMAKE_CURRENT_SOURCE_DIR}/Plugins/Linux/x86_64/libimucap.so.meta
    COMMENT "Staging the Unity package and its tarball")
  add_custom_target(unity_package ALL DEPENDS ${IMUCAP_UNITY_TARBALL})
else()
  message(STATUS "unity_package: the native plugin is staged for Linux x86_64 only (this build: "
                 "${CMAKE_SYSTEM_NAME} ${CMAKE_SYSTEM_PROCESSOR})")
  set(IMUCAP_UNITY_TARBALL "" PARENT_SCOPE)
endif()
