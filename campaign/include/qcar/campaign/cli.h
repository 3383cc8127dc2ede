#pragma once
// `qcar campaign plan|run|status|report CAMPAIGN.toml` (docs/campaign.md),
// and the hidden `qcar campaign worker` / `qcar campaign job` that the
// engines and external runners start.
namespace CLI {
class App;
}

namespace qcar::campaign {

void add_campaign_command(CLI::App& app);

}  // namespace qcar::campaign
