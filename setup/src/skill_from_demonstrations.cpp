#include "gpmpc/setup/skill_from_demonstrations.hpp"

#include <filesystem>

#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/core/skill/lasa_skills.hpp"
#include "gpmpc/setup/demonstration_readers.hpp"

namespace gpmpc::setup {

core::DemonstrationSet read_demonstration_set(const DemonstrationsConfig& d) {
  const std::filesystem::path file = d.resolved_file;
  try {
    return file.extension() == ".csv" ? read_demonstrations_csv(file, d.position_unit.empty() ? "mm" : d.position_unit)
                                      : read_lasa_mat(file);
  } catch (const DemonstrationReadError& e) {
    throw ConfigError(e.what());
  }
}

core::DemonstrationStatistics demonstration_statistics(const DemonstrationsConfig& d) {
  const std::filesystem::path file = d.resolved_file;
  const core::DemonstrationSet set = read_demonstration_set(d);
  try {
    core::DemonstrationStatisticsOptions options;
    options.alignment = d.alignment;
    return core::demonstration_statistics(set, options);
  } catch (const core::SetupError& e) {
    throw ConfigError(file.string() + ": the demonstrations give no statistics: " + e.what());
  }
}

core::SkillSpec skill_from_demonstrations(const DemonstrationsConfig& d, const core::World& world) {
  const core::DemonstrationStatistics stats = demonstration_statistics(d);
  core::LasaSetting setting;
  setting.run = d.lasa_run;
  setting.disturbance_observer = d.disturbance_observer;
  try {
    return core::lasa_wam_skill(stats, setting, core::lasa_wam_mapping(), world);
  } catch (const core::SetupError& e) {
    throw ConfigError(std::string("the LASA skill cannot be built: ") + e.what());
  }
}

core::SkillSpec demonstration_base_skill(const DemonstrationsConfig& d, const core::World& world) {
  const core::DemonstrationStatistics stats = demonstration_statistics(d);
  try {
    return core::demonstration_skill(world, stats, d.settings);
  } catch (const core::SetupError& e) {
    throw ConfigError(d.resolved_file + ": the skill cannot be built from these demonstrations: " + e.what());
  }
}

}  // namespace gpmpc::setup
