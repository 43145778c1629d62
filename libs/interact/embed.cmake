# Writes OUT (a .cpp) holding the bytes of IN as imucap::interact::detail::kDefaultTemplates.
file(READ ${IN} hex HEX)
string(LENGTH "${hex}" n)
math(EXPR size "${n} / 2")
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," bytes "${hex}")
file(WRITE ${OUT} "// Generated from ${IN}; do not edit.\n#include <cstddef>\nnamespace imucap::interact::detail {\n"
  "extern const unsigned char kDefaultTemplates[];\nextern const std::size_t kDefaultTemplatesSize;\n"
  "const unsigned char kDefaultTemplates[] = {${bytes} 0x00};\n"
  "const std::size_t kDefaultTemplatesSize = ${size};\n}\n")
