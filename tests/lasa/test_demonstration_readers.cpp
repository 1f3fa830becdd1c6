#include <unistd.h>

#include <cmath>
#include <fstream>
#include <string>

#include <catch2/catch.hpp>

#include "gpmpc/setup/demonstration_readers.hpp"
#include "lasa_test_support.hpp"

namespace fs = std::filesystem;
using gpmpc::setup::DemonstrationReadError;
using gpmpc::setup::read_demonstrations_csv;
using gpmpc::setup::read_lasa_mat;

namespace {

// A file of the given text in a fresh temporary folder.
fs::path write_file(const std::string& name, const std::string& text) {
  const fs::path dir = fs::temp_directory_path() / ("gpmpc_lasa_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path file = dir / name;
  std::ofstream(file) << text;
  return file;
}

}  // namespace

TEST_CASE("the CSV reader groups rows by demo index, in index order", "[lasa][csv]") {
  const fs::path file = write_file("two.csv",
                                   "# two demos, rows interleaved\n"
                                   "demo,time_s,x,y\n"
                                   "1,0.0,10,20\n"
                                   "0,0.0,1,2\n"
                                   "\n"
                                   "0,0.5,3,4\n"
                                   "1,0.25,11,21\n"
                                   "1,0.75, 12 ,22\n");
  const auto set = read_demonstrations_csv(file, "mm");
  CHECK(set.name == "two");
  CHECK(set.position_unit == "mm");
  REQUIRE(set.coordinate_names == std::vector<std::string>{"x", "y"});
  REQUIRE(set.demos.size() == 2);
  CHECK(set.demos[0].times_s == std::vector<double>{0.0, 0.5});
  CHECK(set.demos[0].positions[1] == std::vector<double>{2.0, 4.0});
  CHECK(set.demos[1].times_s == std::vector<double>{0.0, 0.25, 0.75});
  CHECK(set.demos[1].positions[0] == std::vector<double>{10.0, 11.0, 12.0});
}

TEST_CASE("CSV errors name the file, the line and the expected form", "[lasa][csv]") {
  using Catch::Matchers::Contains;
  const std::string header = "demo,time_s,x,y\n";
  SECTION("a row with too few fields") {
    const fs::path f = write_file("short.csv", header + "0,0.0,1,2\n0,0.1,1\n");
    REQUIRE_THROWS_AS(read_demonstrations_csv(f), DemonstrationReadError);
    REQUIRE_THROWS_WITH(read_demonstrations_csv(f), Contains(f.string() + ":3") && Contains("expected 4 fields") &&
                                                        Contains("demo,time_s,x,y") && Contains("got 3"));
  }
  SECTION("a value that is not a number") {
    const fs::path f = write_file("nan.csv", header + "0,0.0,1,abc\n");
    REQUIRE_THROWS_WITH(read_demonstrations_csv(f), Contains(":2") && Contains("'abc'") && Contains("column 'y'"));
  }
  SECTION("times that do not increase within a demo") {
    const fs::path f = write_file("time.csv", header + "0,0.0,1,2\n0,0.2,1,2\n0,0.2,1,2\n");
    REQUIRE_THROWS_WITH(read_demonstrations_csv(f), Contains(":4") && Contains("demo 0") && Contains("not after"));
  }
  SECTION("no header") {
    const fs::path f = write_file("noheader.csv", "0,0.0,1,2\n");
    REQUIRE_THROWS_WITH(read_demonstrations_csv(f), Contains(":1") && Contains("expected the header 'demo,time_s"));
  }
  SECTION("a gap in the demo indices") {
    const fs::path f = write_file("gap.csv", header + "0,0,1,2\n0,1,1,2\n2,0,1,2\n2,1,1,2\n");
    REQUIRE_THROWS_WITH(read_demonstrations_csv(f), Contains("demo 1 has no rows"));
  }
  SECTION("a demo of one row") {
    const fs::path f = write_file("one.csv", header + "0,0,1,2\n");
    REQUIRE_THROWS_WITH(read_demonstrations_csv(f), Contains("demo 0 has fewer than two rows"));
  }
  SECTION("a negative or fractional demo index") {
    const fs::path f = write_file("index.csv", header + "0.5,0,1,2\n");
    REQUIRE_THROWS_WITH(read_demonstrations_csv(f), Contains(":2") && Contains("not an integer >= 0"));
  }
  SECTION("a missing file") {
    REQUIRE_THROWS_WITH(read_demonstrations_csv("/nonexistent/demos.csv"),
                        Contains("/nonexistent/demos.csv") && Contains("cannot be opened"));
  }
}

TEST_CASE("the MAT reader rejects a file that is not a MAT file, naming it", "[lasa][mat]") {
  const fs::path f = write_file("fake.mat", "not a MAT file at all\n");
  REQUIRE_THROWS_AS(read_lasa_mat(f), DemonstrationReadError);
  REQUIRE_THROWS_WITH(read_lasa_mat(f), Catch::Matchers::Contains(f.string()));
}

TEST_CASE("the MAT reader reads LASA's GShape in place", "[lasa][mat]") {
  const fs::path file = gpmpc::test::lasa_directory() / "GShape.mat";
  if (gpmpc::test::skip_without_lasa(file)) return;
  const auto set = read_lasa_mat(file);
  CHECK(set.name == "GShape");
  CHECK(set.coordinates() == 2);
  REQUIRE(set.demos.size() == 7);
  for (const auto& d : set.demos) {
    REQUIRE(d.times_s.size() == 1000);
    REQUIRE(d.positions.size() == 2);
    CHECK(d.times_s.front() == 0.0);
    // GShape's demos last 4.69–6.75 s and all end exactly at the goal (0, 0).
    CHECK(d.times_s.back() > 4.6);
    CHECK(d.times_s.back() < 6.8);
    CHECK(d.positions[0].back() == 0.0);
    CHECK(d.positions[1].back() == 0.0);
    // They start away from it.
    CHECK(std::hypot(d.positions[0].front(), d.positions[1].front()) > 10.0);
  }
  CHECK(set.demos[0].times_s.back() != set.demos[1].times_s.back());
  const auto shapes = gpmpc::setup::lasa_shapes(gpmpc::test::lasa_directory());
  CHECK(shapes.size() == 30);
}
