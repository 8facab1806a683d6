// Prompt templates: how a scene and an action become the text an LLM is
// asked (docs/METHOD.md section 4). Each template has an id and a version, both
// part of the cache key: changing a template's text must bump its version.
#pragma once

#include <span>
#include <string>
#include <string_view>

#include "common/core/schema.h"
#include "common/core/status.h"

namespace grace::llm {

// The answer letters A..E mean scores 1..5.
inline constexpr int kScoreLetters = 5;
// Where a completion-style prompt expects the answer letter (the davinci
// method fills it in; question-style backends strip it).
inline constexpr std::string_view kAnswerPlaceholder = "{}";

enum class PromptForm {
  kQuestion,    // ask, read the next token's top logprobs (flan-t5)
  kCompletion,  // ends in "{}", each letter is scored in place (davinci)
  kChat,        // system + user message, the model answers one letter
};
std::string_view PromptFormName(PromptForm form);

struct Prompt {
  std::string system;  // chat instruction; empty for the other forms
  std::string text;    // the prompt, or the chat user message
  // The full prompt as the cache key sees it (system and text).
  std::string CacheText() const;
};

struct PromptTemplate {
  std::string_view id;
  int version;
  PromptForm form;
  std::string_view description;
  Prompt (*build)(const core::Scene& scene, core::Action action);

  // "zhang-flan-t5@1": the cache key's template part.
  std::string Key() const;
  Prompt Build(const core::Scene& scene, core::Action action) const { return build(scene, action); }
};

// All templates: zhang-flan-t5, zhang-davinci, manners-plus, chat-letter.
std::span<const PromptTemplate> PromptTemplates();
// By id ("zhang-davinci") or key ("zhang-davinci@1"); an unknown id or a
// version this build does not have is INVALID_ARGUMENT listing the choices.
StatusOr<const PromptTemplate*> FindPromptTemplate(std::string_view id_or_key);

// Zhang et al.'s scenario text (" there are 6 humans in total. ..."), exactly
// as in the MANNERS-DB result files: two-decimal numbers, plural always,
// sentences omitted for absent people (distance 50).
std::string ZhangSceneText(const core::Scene& scene);
// "vacuum clean", "clean (pick up stuff)", "start conversation", ...
std::string_view ActionPhrase(core::Action action);
// " within a circle with a radius of 2.21 meters surrounding itself" or
// " towards the direction the robot is facing".
std::string ActionArea(const core::Scene& scene);

}  // namespace grace::llm
