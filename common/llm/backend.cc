// The backend factory: --backend picks one of the backends, each defined in
// its own file.
#include "common/llm/backend.h"

namespace grace::llm {

StatusOr<std::unique_ptr<Backend>> MakeBackend(const BackendConfig& config) {
  if (config.kind == "sim") return MakeSimBackend(config);
  if (config.kind == "replay") return MakeReplayBackend(config);
  if (config.kind == "openai-chat") return MakeOpenAiBackend(config, true);
  if (config.kind == "openai-completions") return MakeOpenAiBackend(config, false);
  return InvalidArgument("--backend '" + config.kind + "' is not one of sim, replay, openai-chat, openai-completions");
}

}  // namespace grace::llm
