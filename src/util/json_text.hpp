// Internal: JSON as text for every front end. A file name or a request line need not be UTF-8
// (Linux paths are bytes); nlohmann's dump() throws on such a string, which once ended `serve`
// for every client. Invalid bytes become U+FFFD instead.
#pragma once

#include <string>

namespace eigenskill::util {

template <class Json>
std::string json_text(const Json& j, int indent = -1) {
  return j.dump(indent, ' ', false, Json::error_handler_t::replace);
}

}  // namespace eigenskill::util
