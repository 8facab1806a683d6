add_subdirectory(gate)
add_subdirectory(llm)
add_subdirectory(autoencoder)
add_subdirectory(orchestrator)
