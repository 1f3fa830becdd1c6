// The .qpseq reader: a valid file round-trips; malformed files fail with the
// file, line, token number and what was expected.
#include <cstdio>
#include <fstream>
#include <string>

#include <catch2/catch.hpp>

#include "gpmpc/setup/qpseq_reader.hpp"

namespace {

// A temporary file removed at scope exit.
class TempFile {
 public:
  explicit TempFile(const std::string& text) {
    char name[] = "/tmp/gpmpc_qpseq_test_XXXXXX";
    const int fd = mkstemp(name);
    REQUIRE(fd >= 0);
    close_fd(fd);
    path_ = name;
    std::ofstream(path_) << text;
  }
  ~TempFile() { std::remove(path_.c_str()); }
  const std::string& path() const { return path_; }

 private:
  static void close_fd(int fd);
  std::string path_;
};

}  // namespace

#include <unistd.h>
void TempFile::close_fd(int fd) { ::close(fd); }

namespace {

const char* kValid =
    "qpseq 1  # header\n"
    "# a comment line\n"
    "QP 2 1\n"
    "H 2 0 0 2\n"
    "g -1 +1\n"
    "lb -inf 0\n"
    "ub inf 1e300\n"
    "A 1 1\n"
    "lbA -1\n"
    "ubA 1\n"
    "x 0.5 0\n"
    "END\n"
    "QP 1 0\n"
    "H 1 g 0 lb -1 ub 1 A lbA ubA END\n";

std::string error_of(const std::string& text) {
  TempFile file(text);
  try {
    gpmpc::qpseq::read_qpseq_file(file.path());
  } catch (const gpmpc::qpseq::FormatError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("A valid qpseq file is read completely", "[qp][qpseq]") {
  TempFile file(kValid);
  const auto problems = gpmpc::qpseq::read_qpseq_file(file.path());
  REQUIRE(problems.size() == 2);
  const auto& p = problems[0];
  REQUIRE(p.n == 2);
  REQUIRE(p.m == 1);
  REQUIRE(p.H(1, 1) == 2.0);
  REQUIRE(p.g[1] == 1.0);
  REQUIRE(p.lb[0] == -std::numeric_limits<double>::infinity());
  REQUIRE(p.ub[0] == std::numeric_limits<double>::infinity());
  REQUIRE(p.ub[1] == 1e300);
  REQUIRE(p.A(0, 1) == 1.0);
  REQUIRE(p.has_reference);
  REQUIRE(p.x_reference[0] == 0.5);
  REQUIRE(problems[1].m == 0);
  REQUIRE_FALSE(problems[1].has_reference);
  REQUIRE(problems[1].index == 1);
}

TEST_CASE("Malformed qpseq files name the place and what was expected", "[qp][qpseq]") {
  const std::string bad_number = error_of("qpseq 1\nQP 1 0\nH 1\ng abc\n");
  REQUIRE_THAT(bad_number, Catch::Contains(":4:") && Catch::Contains("token 9") &&
                               Catch::Contains("expected a number of 'g'") && Catch::Contains("'abc'"));
  REQUIRE_THAT(error_of("qpsek 1\n"), Catch::Contains(":1:") && Catch::Contains("expected 'qpseq'"));
  REQUIRE_THAT(error_of("qpseq 2\n"), Catch::Contains("expected format version 1"));
  REQUIRE_THAT(error_of("qpseq 1\nQP 1 0\nH 1\ng 0\nlb 0\n"),
               Catch::Contains("expected 'ub'") && Catch::Contains("end of file"));
  REQUIRE_THAT(error_of("qpseq 1\nQP 1 0\nH 1 g 0 lb 0 ub 1 A lbA ubA x 1 2\n"),
               Catch::Contains("expected 'END'") && Catch::Contains("'2'"));
  REQUIRE_THAT(error_of("qpseq 1\nQP -1 0\n"), Catch::Contains("expected the number of variables n"));
  REQUIRE_THAT(error_of("qpseq 1\nQP 1 0\nH nan\n"), Catch::Contains("not NaN"));
  REQUIRE_THAT(error_of("qpseq 1\nEND\n"), Catch::Contains("expected 'QP'"));
  REQUIRE_THAT(error_of(""), Catch::Contains("expected 'qpseq'"));
}

TEST_CASE("A missing qpseq file is reported with its path", "[qp][qpseq]") {
  REQUIRE_THROWS_WITH(gpmpc::qpseq::read_qpseq_file("/nonexistent/file.qpseq"),
                      Catch::Contains("/nonexistent/file.qpseq") && Catch::Contains("cannot open"));
}
