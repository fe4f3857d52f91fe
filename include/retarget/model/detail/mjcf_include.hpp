#pragma once
// MJCF's <include file="..."/>, expanded as MuJoCo expands it (and several <worldbody>
// sections merged, as a scene that includes its robot has them): the element is replaced by the
// children of the included file's <mujoco> root, anywhere in the tree and recursively, every
// file name relative to the main file's directory, no file included twice. The elements that
// come from an included file keep their file and line for the reader's messages
// (`at()` in mjcf_attributes.hpp looks them up while the model is read).

#include <tinyxml2.h>

#include <filesystem>
#include <map>
#include <set>
#include <string>

#include "retarget/core/error.hpp"
#include "retarget/model/detail/mjcf_attributes.hpp"

namespace retarget::detail::mjcf {

/// Records where each element of `clone` (a copy of `original`, from `file`) was written.
inline void recordOrigins(const tinyxml2::XMLElement* original, const tinyxml2::XMLElement* clone,
                          const std::string& file, Origins& origins) {
  origins[clone] = {file, original->GetLineNum()};
  const tinyxml2::XMLElement* o = original->FirstChildElement();
  const tinyxml2::XMLElement* c = clone->FirstChildElement();
  for (; o && c; o = o->NextSiblingElement(), c = c->NextSiblingElement())
    recordOrigins(o, c, file, origins);
}

/// Expands every <include> below `e` (see above). `source` names the main file in messages;
/// `directory` is its directory (empty: text without a file, which cannot include).
inline void expandIncludes(tinyxml2::XMLDocument& doc, tinyxml2::XMLElement* e,
                           const std::filesystem::path& directory, const std::string& source,
                           Origins& origins, std::set<std::string>& included) {
  for (tinyxml2::XMLElement* c = e->FirstChildElement(); c;) {
    if (std::string(c->Name()) != "include") {
      expandIncludes(doc, c, directory, source, origins, included);
      c = c->NextSiblingElement();
      continue;
    }
    const std::string where = at(source, c);
    const char* name = c->Attribute("file");
    if (!name || !*name) throw Error(where + ": no 'file' attribute");
    if (directory.empty())
      throw Error(where +
                  ": MJCF text read without its directory cannot include files (load "
                  "the file itself)");
    const std::filesystem::path path = directory / name;
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec))
      throw Error(where + ": no file '" + path.string() + "'");
    const std::string key = std::filesystem::weakly_canonical(path, ec).string();
    if (!included.insert(key.empty() ? path.string() : key).second)
      throw Error(where + ": '" + std::string(name) + "' is included twice");
    tinyxml2::XMLDocument part;
    if (part.LoadFile(path.string().c_str()) != tinyxml2::XML_SUCCESS)
      throw Error(
          where + ": cannot read '" + path.string() + "'" +
          (part.ErrorID() == tinyxml2::XML_ERROR_FILE_NOT_FOUND ||
                   part.ErrorID() == tinyxml2::XML_ERROR_FILE_COULD_NOT_BE_OPENED
               ? std::string()
               : " (line " + std::to_string(part.ErrorLineNum()) + ": " + part.ErrorName() + ")"));
    const tinyxml2::XMLElement* root = part.RootElement();
    if (!root || std::string(root->Name()) != "mujoco")
      throw Error(where + ": '" + path.string() +
                  "' is not an MJCF file (its root is not <mujoco>)");
    tinyxml2::XMLNode* after = c;
    for (const tinyxml2::XMLElement* k = root->FirstChildElement(); k;
         k = k->NextSiblingElement()) {
      tinyxml2::XMLNode* clone = k->DeepClone(&doc);
      e->InsertAfterChild(after, clone);
      recordOrigins(k, clone->ToElement(), path.string(), origins);
      after = clone;
    }
    tinyxml2::XMLElement* next = c->NextSiblingElement();  // the first element included, if any
    e->DeleteChild(c);
    c = next;  // what was included is expanded in turn (its own includes)
  }
}

/// Several <worldbody> sections (a scene that includes its robot and adds a floor) as MuJoCo
/// reads them: one, in file order. Their children move into the first.
inline void mergeWorldbodies(tinyxml2::XMLElement* root, const std::string& source) {
  tinyxml2::XMLElement* first = root->FirstChildElement("worldbody");
  if (!first) return;
  for (tinyxml2::XMLElement* w = first->NextSiblingElement("worldbody"); w;) {
    if (w->FirstAttribute())
      throw Error(at(source, w) + ": attributes on a second <worldbody> are not supported");
    while (tinyxml2::XMLNode* child = w->FirstChild()) first->InsertEndChild(child);
    tinyxml2::XMLElement* next = w->NextSiblingElement("worldbody");
    root->DeleteChild(w);
    w = next;
  }
}

}  // namespace retarget::detail::mjcf
