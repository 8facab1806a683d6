// Regression for the TSan build's header/library mismatch (CMakeLists.txt,
// -U__SANITIZE_THREAD__): a message with a map field, on an arena, filled,
// parsed and freed on one thread. Built with __SANITIZE_THREAD__ set,
// protobuf's headers give MapFieldBase two more members than Debian's
// libprotobuf has, and the arena's destructor (Scene::ArenaDtor ->
// MapFieldBase::Destruct in the library) frees a wrong pointer and dies.
// There is no thread here, so any report is the mismatch, not a race.
#include <cstdio>
#include <string>

#include <google/protobuf/arena.h>

#include "grace/v1/types.pb.h"

int main() {
  std::size_t features = 0;
  {
    google::protobuf::Arena arena;
    auto* scene = google::protobuf::Arena::CreateMessage<grace::v1::Scene>(&arena);
    scene->set_scene_id("abi");
    (*scene->mutable_features_by_name())["Number of people"] = 3.0;
    (*scene->mutable_features_by_name())["Group radius"] = 1.5;
    const std::string bytes = scene->SerializeAsString();
    auto* parsed = google::protobuf::Arena::CreateMessage<grace::v1::Scene>(&arena);
    if (!parsed->ParseFromString(bytes)) {
      std::fprintf(stderr, "parse failed\n");
      return 1;
    }
    features = parsed->features_by_name().size();
    auto* info = google::protobuf::Arena::CreateMessage<grace::v1::ModelInfo>(&arena);
    (*info->mutable_details())["family"] = "abi";
  }  // the arena runs the messages' ArenaDtor here
  if (features != 2) {
    std::fprintf(stderr, "parsed %zu features, expected 2\n", features);
    return 1;
  }
  std::printf("map messages on an arena: filled, parsed and freed\n");
  return 0;
}
