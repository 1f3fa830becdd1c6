// Reader for QP sequence files (.qpseq, optionally gzip-compressed), the
// format of ../shared/formats/qpseq.md. It is I/O and lives outside core/.
#pragma once

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace gpmpc::qpseq {

// A malformed or unreadable file. The message names the file, the line and
// the token number, and what was expected there.
class FormatError : public std::runtime_error {
 public:
  explicit FormatError(const std::string& what) : std::runtime_error(what) {}
};

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// minimize 1/2 x'Hx + g'x  s.t.  lb <= x <= ub,  lbA <= A x <= ubA
struct QpProblem {
  int index = 0;  // position in the file, from 0
  int n = 0;
  int m = 0;
  Eigen::MatrixXd H;         // n x n
  Eigen::VectorXd g;         // n
  Eigen::VectorXd lb, ub;    // n
  RowMatrix A;               // m x n
  Eigen::VectorXd lbA, ubA;  // m
  bool has_reference = false;
  Eigen::VectorXd x_reference;  // n, if has_reference
};

// Reads problems one at a time, so that a long sequence can be processed
// without holding it all.
class QpseqReader {
 public:
  // Opens the file and checks the header; throws FormatError.
  explicit QpseqReader(const std::string& path);
  ~QpseqReader();
  QpseqReader(const QpseqReader&) = delete;
  QpseqReader& operator=(const QpseqReader&) = delete;

  // Reads the next problem into `problem`; false at the end of the file.
  // Throws FormatError on malformed input.
  bool next(QpProblem& problem);

  const std::string& path() const noexcept { return path_; }

 private:
  class Tokenizer;
  std::string path_;
  std::unique_ptr<Tokenizer> tokens_;
  int problems_read_ = 0;
};

// Reads a whole file; throws FormatError.
std::vector<QpProblem> read_qpseq_file(const std::string& path);

// Objective 1/2 x'Hx + g'x.
double objective(const QpProblem& problem, const Eigen::VectorXd& x);

// Largest violation of a bound or row, each row normalised to unit 2-norm
// (bound and value divided by the row norm), divided by
// max(1, |normalised bound|). Zero rows count their own bounds' violation of 0.
double max_scaled_violation(const QpProblem& problem, const Eigen::VectorXd& x);

}  // namespace gpmpc::qpseq
