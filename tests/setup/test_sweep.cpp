// Sweep files (setup/include/gpmpc/setup/sweep.hpp): the expansion into
// runs, their ids and configurations, and the errors, each naming the
// sweep file's line.
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <catch2/catch.hpp>

#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/sweep.hpp"

namespace {

namespace fs = std::filesystem;
using Catch::Matchers::Contains;
using gpmpc::setup::ConfigError;
using gpmpc::setup::load_sweep;
using gpmpc::setup::parse_config;

struct Folder {
  Folder() {
    dir = fs::temp_directory_path() / ("gpmpc-sweep-test-" + std::to_string(::getpid()));
    fs::create_directories(dir);
  }
  ~Folder() { fs::remove_all(dir); }
  fs::path write(const std::string& name, const std::string& text) const {
    std::ofstream(dir / name) << text;
    return dir / name;
  }
  fs::path dir;
};

// A few demos of a small arc in the LASA units, ending at the goal (0, 0).
void write_demos(const fs::path& file) {
  std::ofstream csv(file);
  csv << "demo,time_s,x,y\n";
  for (int d = 0; d < 3; ++d)
    for (int k = 0; k <= 40; ++k) {
      const double s = 1.0 - k / 40.0;
      csv << d << ',' << 0.05 * k * (1.0 + 0.1 * d) << ',' << -20.0 * s << ',' << 5.0 * std::sin(3.0 * s) + d << '\n';
    }
}

std::string error_of(const Folder& folder, const std::string& text) {
  const fs::path file = folder.write("broken-sweep.toml", text);
  try {
    load_sweep(file);
  } catch (const ConfigError& e) {
    return e.what();
  }
  FAIL("the sweep loaded: " << text);
  return {};
}

const char* kHeader = "sweep_version = 1\n[sweep]\nbase = \"builtin:planar-joint\"\n";

}  // namespace

TEST_CASE("a sweep expands into the product of its axes, first axis slowest, with stable ids", "[sweep]") {
  Folder folder;
  const fs::path file = folder.write("errors.toml", std::string(kHeader) +
                                                        "[set.skill]\nduration_s = 4.0\n"
                                                        "[[axis]]\nname = \"error\"\n"
                                                        "key = \"skill.model_error.relative_error\"\n"
                                                        "values = [0.1, 0.25]\n"
                                                        "[[axis]]\nkey = \"skill.observer.enabled\"\n"
                                                        "values = [false, true]\n"
                                                        "[[axis]]\nkey = \"skill.weights.torque\"\n"
                                                        "values = [[0.0, 0.0], [0.01, 0.02]]\n"
                                                        "labels = [\"none\", \"some\"]\n");
  const auto sweep = load_sweep(file);
  CHECK(sweep.name == "errors");
  REQUIRE(sweep.axes.size() == 3);
  CHECK(sweep.axes[1].name == "enabled");
  CHECK(sweep.axes[0].labels == std::vector<std::string>{"0.1", "0.25"});
  CHECK(sweep.axes[2].labels == std::vector<std::string>{"none", "some"});
  CHECK(sweep.axes[0].line == 6);
  REQUIRE(sweep.runs.size() == 8);
  CHECK(sweep.runs[0].id == "error-0.1+enabled-false+torque-none");
  CHECK(sweep.runs[1].id == "error-0.1+enabled-false+torque-some");
  CHECK(sweep.runs[2].id == "error-0.1+enabled-true+torque-none");
  CHECK(sweep.runs[7].id == "error-0.25+enabled-true+torque-some");
  for (const auto& run : sweep.runs) {
    CHECK(run.experiment == "planar-joint");
    CHECK(run.problem.empty());
  }
  // Every run's configuration holds its own values and the [set] ones.
  const auto last = parse_config(sweep.runs[7].config_toml, "run 7");
  CHECK(last.world.model_error.relative_error == 0.25);
  CHECK(last.skill.disturbance_observer);
  CHECK(last.skill.torque_weight[0] == 0.01);
  CHECK(last.skill.torque_weight[1] == 0.02);
  CHECK(last.skill.duration_s == 4.0);
  const auto first = parse_config(sweep.runs[0].config_toml, "run 0");
  CHECK(first.world.model_error.relative_error == 0.1);
  CHECK_FALSE(first.skill.disturbance_observer);
  // The same file gives the same runs.
  const auto again = load_sweep(file);
  for (std::size_t i = 0; i < sweep.runs.size(); ++i) {
    CHECK(again.runs[i].id == sweep.runs[i].id);
    CHECK(again.runs[i].config_toml == sweep.runs[i].config_toml);
  }
}

TEST_CASE("a sweep's runs may change the experiment, and a base file's settings carry over", "[sweep]") {
  Folder folder;
  folder.write("base.toml", "config_version = 1\n[skill]\nbase = \"planar-joint\"\nhorizon = 45\n");
  const fs::path file = folder.write("bases.toml",
                                     "sweep_version = 1\n[sweep]\nname = \"bases\"\nbase = \"base.toml\"\n"
                                     "[[axis]]\nkey = \"skill.base\"\nvalues = [\"planar-joint\", \"planar-task\"]\n");
  const auto sweep = load_sweep(file);
  REQUIRE(sweep.runs.size() == 2);
  CHECK(sweep.runs[0].experiment == "planar-joint");
  CHECK(sweep.runs[1].experiment == "planar-task");
  CHECK(parse_config(sweep.runs[1].config_toml, "run").skill.horizon == 45);
}

TEST_CASE("a run whose demonstration file is missing is planned with its reason, the others whole", "[sweep][lasa]") {
  Folder folder;
  fs::create_directories(folder.dir / "demos");
  write_demos(folder.dir / "demos" / "arc.csv");
  // The base names its file relative to its own folder, the axis relative
  // to the sweep's: both must reach the run's own folder as absolute paths.
  folder.write("demos/base.toml",
               "config_version = 1\n[skill]\nbase = \"lasa-wam4\"\n[demonstrations]\nfile = \"arc.csv\"\n"
               "lasa_run = \"zero-torque-cost\"\n");
  const fs::path file = folder.write("files.toml",
                                     "sweep_version = 1\n[sweep]\nbase = \"demos/base.toml\"\n"
                                     "[[axis]]\nkey = \"demonstrations.observer\"\nvalues = [true]\n");
  const auto one = load_sweep(file);
  REQUIRE(one.runs.size() == 1);
  CHECK(one.runs[0].experiment == "lasa");
  CHECK(one.runs[0].problem.empty());
  CHECK_THAT(one.runs[0].config_toml, Contains((folder.dir / "demos" / "arc.csv").string()));
  CHECK(parse_config(one.runs[0].config_toml, "elsewhere/config.toml").from_demonstrations);

  const fs::path two =
      folder.write("two.toml",
                   "sweep_version = 1\n[sweep]\nbase = \"demos/base.toml\"\n"
                   "[[axis]]\nkey = \"demonstrations.file\"\nvalues = [\"demos/arc.csv\", \"demos/missing.csv\"]\n");
  const auto sweep = load_sweep(two);
  REQUIRE(sweep.runs.size() == 2);
  CHECK(sweep.runs[0].id == "file-demos_arc.csv");
  CHECK(sweep.runs[0].problem.empty());
  CHECK_THAT(sweep.runs[1].problem, Contains("missing.csv") && Contains("demonstrations.file"));
  CHECK(sweep.runs[1].experiment == "lasa");
  // What the reader throws for it is the missing-file kind.
  CHECK_THROWS_AS(parse_config(sweep.runs[1].config_toml, "run"), gpmpc::setup::MissingInputError);
}

TEST_CASE("sweep errors name the sweep file's line and the key", "[sweep]") {
  Folder folder;
  SECTION("a value the configuration refuses names the axis") {
    const auto m = error_of(folder, std::string(kHeader) + "[[axis]]\nkey = \"skill.horizon\"\nvalues = [20, 33]\n");
    CHECK_THAT(m, Contains("broken-sweep.toml:4") && Contains("axis horizon") && Contains("horizon-33") &&
                      Contains("skill.horizon"));
  }
  SECTION("a misspelt configuration key") {
    const auto m =
        error_of(folder, std::string(kHeader) + "[[axis]]\nkey = \"skill.wieghts.torque\"\nvalues = [0.1]\n");
    CHECK_THAT(m, Contains("broken-sweep.toml:4") && Contains("unknown key skill.wieghts"));
  }
  SECTION("a name that is not a folder's") {
    const auto m = error_of(folder, "sweep_version = 1\n[sweep]\nname = \"../up\"\nbase = \"builtin:planar-joint\"\n");
    CHECK_THAT(m, Contains("broken-sweep.toml:3") && Contains("sweep.name"));
  }
  SECTION("an axis name that cannot build an id") {
    const auto m =
        error_of(folder, std::string(kHeader) + "[[axis]]\nname = \"a=b\"\nkey = \"skill.horizon\"\nvalues = [20]\n");
    CHECK_THAT(m, Contains("broken-sweep.toml:5") && Contains("axis[1].name"));
  }
  SECTION("an unknown key of the sweep file") {
    const auto m = error_of(folder, std::string(kHeader) + "jobs = 2\n");
    CHECK_THAT(m, Contains("broken-sweep.toml:4") && Contains("sweep.jobs") && Contains("unknown key"));
  }
  SECTION("an axis without values") {
    const auto m = error_of(folder, std::string(kHeader) + "[[axis]]\nkey = \"skill.horizon\"\nvalues = []\n");
    CHECK_THAT(m, Contains("broken-sweep.toml:6") && Contains("axis[1].values") && Contains("non-empty"));
  }
  SECTION("two values with one label") {
    const auto m =
        error_of(folder, std::string(kHeader) + "[[axis]]\nkey = \"skill.name\"\nvalues = [\"a b\", \"a/b\"]\n");
    CHECK_THAT(m, Contains("broken-sweep.toml:6") && Contains("a_b") && Contains("labels"));
  }
  SECTION("labels that do not match the values") {
    const auto m = error_of(
        folder, std::string(kHeader) + "[[axis]]\nkey = \"skill.horizon\"\nvalues = [20, 45]\nlabels = [\"short\"]\n");
    CHECK_THAT(m, Contains("broken-sweep.toml:7") && Contains("2 strings"));
  }
  SECTION("two axes on one key") {
    const auto m = error_of(folder, std::string(kHeader) +
                                        "[[axis]]\nkey = \"skill.horizon\"\nvalues = [20]\n"
                                        "[[axis]]\nname = \"n\"\nkey = \"skill.horizon\"\nvalues = [45]\n");
    CHECK_THAT(m, Contains("broken-sweep.toml:7") && Contains("two axes set skill.horizon"));
  }
  SECTION("a base file that is not there") {
    const auto m = error_of(folder, "sweep_version = 1\n[sweep]\nbase = \"nowhere.toml\"\n");
    CHECK_THAT(m, Contains("broken-sweep.toml:3") && Contains("sweep.base") && Contains("nowhere.toml"));
  }
  SECTION("no version") {
    const auto m = error_of(folder, "[sweep]\nbase = \"builtin:planar-joint\"\n");
    CHECK_THAT(m, Contains("sweep_version = 1"));
  }
  SECTION("not TOML") {
    const auto m = error_of(folder, "sweep_version = 1\n[sweep\n");
    CHECK_THAT(m, Contains("broken-sweep.toml:2") && Contains("not valid TOML"));
  }
}
