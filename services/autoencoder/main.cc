// grace-autoencoder: serves a GRACE autoencoder artifact (grace train ae --out FILE).
#include "common/rpc/model_service_main.h"
#include "services/autoencoder/autoencoder_service.h"

int main(int argc, char** argv) {
  return grace::rpc::RunModelService<grace::services::autoencoder::AutoencoderService>(
      argc, argv,
      {.binary = "grace-autoencoder",
       .service = "autoencoder",
       .description =
           "grace-autoencoder: the GRACE autoencoder service (grace.v1.AutoencoderService). Correct(S_LLM, E_human) -> S', "
           "E' and Explain(S_human) -> explanations, in batches. Health is NOT_SERVING until --model is loaded; "
           "SIGHUP reloads --model from the same path (a bad file keeps the old model); SIGTERM drains in-flight "
           "calls. Exit code 2: the artifact cannot be loaded.",
       .default_port = 7103,
       .default_metrics_port = 9103,
       .model_help = "GRACE autoencoder artifact (JSON, from `grace train ae --out FILE`)"});
}
