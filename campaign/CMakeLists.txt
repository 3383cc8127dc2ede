# qcar::campaign - parameter sweeps and Monte Carlo studies (docs/campaign.md):
# campaign files, designs, the local and Slurm engines, the aggregate.
add_library(qcar_campaign
  src/spec.cpp
  src/design.cpp
  src/runner.cpp
  src/local.cpp
  src/slurm.cpp
  src/aggregate.cpp
  src/cli.cpp)
add_library(qcar::campaign ALIAS qcar_campaign)
target_include_directories(qcar_campaign PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qcar_campaign
  PUBLIC nlohmann_json::nlohmann_json
  PRIVATE qcar::sim qcar::config qcar::controller qcar::plant qcar::road qcar::report
          toml11::toml11 fmt::fmt CLI11::CLI11 Eigen3::Eigen)
# The `qcar` executable is defined in sim/; its campaign subcommand is here.
target_link_libraries(qcar PRIVATE qcar::campaign)
