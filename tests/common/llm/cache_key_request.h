// A top-k cache request as one text line, and its key computed the way
// grace-llm's scorer does (template -> prompt -> CacheText -> MakeCacheKey).
// Shared by cache_key_test.cc and cache_key_main.cc, the helper process
// that the test runs twice to show that keys do not depend on the process
// (address layout, hash seeds, start-up order).
#pragma once

#include <charconv>
#include <sstream>
#include <string>

#include "common/core/schema.h"
#include "common/llm/cache_key.h"
#include "common/llm/prompt.h"

namespace grace::llm::keytest {

struct KeyRequest {
  std::string model_id;
  std::string template_key;  // "zhang-flan-t5@1"
  int k = 5;
  core::Action action = core::Action::kCleaning;
  core::Scene scene;
};

// Tab-separated: model, template, k, action number, robot number, then the
// 29 features as shortest round-trip decimals (std::to_chars).
inline std::string ToLine(const KeyRequest& r) {
  std::string line = r.model_id + "\t" + r.template_key + "\t" + std::to_string(r.k) + "\t" +
                     std::to_string(static_cast<int>(r.action)) + "\t" + std::to_string(static_cast<int>(r.scene.robot));
  for (double v : r.scene.features) {
    char buf[32];
    const auto res = std::to_chars(buf, buf + sizeof buf, v);
    line += "\t" + std::string(buf, res.ptr);
  }
  return line;
}

inline StatusOr<KeyRequest> FromLine(const std::string& line) {
  std::vector<std::string> parts;
  std::stringstream in(line);
  for (std::string part; std::getline(in, part, '\t');) parts.push_back(part);
  if (parts.size() != 5 + core::kSceneFeatureCount) {
    return InvalidArgument("key request line has " + std::to_string(parts.size()) + " fields, expected " +
                           std::to_string(5 + core::kSceneFeatureCount));
  }
  KeyRequest r;
  r.model_id = parts[0];
  r.template_key = parts[1];
  r.k = std::stoi(parts[2]);
  r.action = static_cast<core::Action>(std::stoi(parts[3]));
  r.scene.robot = static_cast<core::Robot>(std::stoi(parts[4]));
  for (int i = 0; i < core::kSceneFeatureCount; ++i) {
    const std::string& p = parts[5 + i];
    double v = 0;
    const auto res = std::from_chars(p.data(), p.data() + p.size(), v);
    if (res.ec != std::errc() || res.ptr != p.data() + p.size()) {
      return InvalidArgument("key request feature " + std::to_string(i) + " '" + p + "' is not a number");
    }
    r.scene.features[i] = v;
  }
  return r;
}

// The prompt text the cache key covers.
inline StatusOr<std::string> CacheText(const KeyRequest& r) {
  auto tmpl = FindPromptTemplate(r.template_key);
  if (!tmpl.ok()) return tmpl.status();
  return (*tmpl)->Build(r.scene, r.action).CacheText();
}

inline StatusOr<CacheKey> KeyOf(const KeyRequest& r) {
  auto text = CacheText(r);
  if (!text.ok()) return text.status();
  auto tmpl = FindPromptTemplate(r.template_key);
  return MakeCacheKey(r.model_id, (*tmpl)->Key(), *text, r.k);
}

}  // namespace grace::llm::keytest
