# imucap::gltf: glTF 2.0 of our skeleton and its take (gltf_export.hpp), built and written with tinygltf (Debian's
# libtinygltf-dev, a shared library there). May use body; runtime's exportGltf uses it (docs/architecture.md).
imucap_add_library(gltf
  SOURCES src/gltf_export.cpp
  PUBLIC_DEPS imucap::body imucap::core
  PRIVATE_DEPS TinyGLTF::TinyGLTF)

imucap_add_test(gltf_tests SINGLE_THREADED SOURCES tests/gltf_export_test.cpp DEPS imucap::gltf TinyGLTF::TinyGLTF LABELS gltf)
