# Run after lcm-gen (C++): the generated decoders check a string's length field only
# against the bytes left, so a negative or zero length (INT32_MIN in a 47-byte heartbeat)
# reaches std::string::assign(p, len - 1) as a huge size and reads past the datagram. This
# adds the missing lower bound to every string length check; the build fails if lcm-gen's
# pattern changes and a header would be left unpatched. (Negative array lengths are
# already safe: the generated resize() throws, and LcmBus counts that as a decode failure.)
foreach(header ${HEADERS})
  file(READ ${header} text)
  string(REGEX REPLACE "if\\((__[A-Za-z0-9_]+) > maxlen - pos\\) return -1;"
                       "if(\\1 < 1 || \\1 > maxlen - pos) return -1;" patched "${text}")
  string(REGEX MATCHALL "__[A-Za-z0-9_]+ < 1 \\|\\|" bounds "${patched}")
  string(REGEX MATCHALL "\\.assign\\(" assign_calls "${patched}")
  list(LENGTH bounds nbounds)
  list(LENGTH assign_calls nassigns)
  if(NOT nbounds EQUAL nassigns)
    message(FATAL_ERROR "${header}: ${nassigns} string decodes but ${nbounds} length checks "
                        "patched; lcm-gen's output changed (cmake/patch_lcm_decoders.cmake)")
  endif()
  if(NOT patched STREQUAL text)
    file(WRITE ${header} "${patched}")
  endif()
endforeach()
