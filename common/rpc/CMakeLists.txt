add_library(grace_rpc STATIC server.cc metrics.cc channel.cc health.cc transport_security.cc limits.cc rate_limiter.cc request_id.cc)
target_link_libraries(grace_rpc PUBLIC grace_core grace_security gRPC::grpc++ gRPC::grpc++_reflection
  prometheus-cpp::pull CLI11::CLI11 spdlog::spdlog fmt::fmt
  PRIVATE absl::synchronization)
