# Writes report_assets.hpp: the report page's template, style and script (tools/report/) as
# raw string literals, so that the `retarget` command carries them (the page it writes needs
# no file beside it). Run at build time: cmake -DSOURCE=<dir> -DOUTPUT=<file> -P embed_report.cmake
set(content "// Generated from tools/report/ by cmake/embed_report.cmake: do not edit.\n#pragma once\n\nnamespace retarget::report::assets {\n")
foreach(pair "html;report.html" "css;report.css" "js;report.js")
  list(GET pair 0 name)
  list(GET pair 1 file)
  file(READ "${SOURCE}/${file}" text)
  string(FIND "${text}" ")RETARGET_ASSET\"" clash)
  if(NOT clash EQUAL -1)
    message(FATAL_ERROR "${file} contains the raw-string delimiter )RETARGET_ASSET\"")
  endif()
  string(APPEND content "inline constexpr const char* ${name} = R\"RETARGET_ASSET(${text})RETARGET_ASSET\";\n")
endforeach()
string(APPEND content "}  // namespace retarget::report::assets\n")
file(WRITE "${OUTPUT}.tmp" "${content}")
file(COPY_FILE "${OUTPUT}.tmp" "${OUTPUT}" ONLY_IF_DIFFERENT)
