#include "gpmpc/setup/qpseq_reader.hpp"

#include <zlib.h>

#include <algorithm>
#include <charconv>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>

namespace gpmpc::qpseq {

// Whitespace-separated tokens from a (possibly gzip-compressed) file, with
// '#' comments; keeps the line and token number for error messages.
class QpseqReader::Tokenizer {
 public:
  explicit Tokenizer(const std::string& path) : path_(path) {
    file_ = gzopen(path.c_str(), "rb");
    if (file_ == nullptr) throw FormatError(path + ": cannot open: " + std::strerror(errno));
    gzbuffer(file_, 1 << 18);
    buffer_.resize(1 << 18);
  }
  ~Tokenizer() {
    if (file_ != nullptr) gzclose(file_);
  }
  Tokenizer(const Tokenizer&) = delete;
  Tokenizer& operator=(const Tokenizer&) = delete;

  // The next token, or an empty string at the end of the file.
  const std::string& next() {
    token_.clear();
    int c = get();
    for (;;) {
      while (c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v') {
        if (c == '\n') ++line_;
        c = get();
      }
      if (c != '#') break;
      while (c != '\n' && c != kEnd) c = get();
    }
    if (c == kEnd) return token_;
    token_line_ = line_;
    while (c != kEnd && c != ' ' && c != '\t' && c != '\r' && c != '\n' && c != '\f' && c != '\v' && c != '#') {
      token_.push_back(static_cast<char>(c));
      c = get();
    }
    if (c == '\n') ++line_;
    if (c == '#') {
      while (c != '\n' && c != kEnd) c = get();
      if (c == '\n') ++line_;
    }
    ++token_number_;
    return token_;
  }

  [[noreturn]] void fail(const std::string& expected, const std::string& found) const {
    std::ostringstream out;
    out << path_ << ":" << token_line_ << ": token " << token_number_ << ": expected " << expected << ", found "
        << (found.empty() ? std::string("end of file") : "'" + found + "'");
    throw FormatError(out.str());
  }

  void expect_keyword(const char* keyword) {
    const std::string& t = next();
    if (t != keyword) fail(std::string("'") + keyword + "'", t);
  }

  double number(const char* what) {
    const std::string& t = next();
    if (t.empty()) fail(what, t);
    const char* begin = t.data();
    const char* end = t.data() + t.size();
    if (*begin == '+') ++begin;
    double value = 0.0;
    const auto [ptr, ec] = std::from_chars(begin, end, value);
    if (ec == std::errc::result_out_of_range) {
      // Overflow and underflow: keep the sign and magnitude strtod gives.
      value = std::strtod(t.c_str(), nullptr);
    } else if (ec != std::errc() || ptr != end) {
      fail(what, t);
    }
    if (std::isnan(value)) fail(std::string(what) + " (not NaN)", t);
    return value;
  }

  int count(const char* what) {
    const std::string& t = next();
    int value = 0;
    const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), value);
    if (t.empty() || ec != std::errc() || ptr != t.data() + t.size() || value < 0) fail(what, t);
    return value;
  }

  const std::string& path() const { return path_; }

 private:
  static constexpr int kEnd = -1;

  int get() {
    if (position_ == filled_) {
      if (eof_) return kEnd;
      const int got = gzread(file_, buffer_.data(), static_cast<unsigned>(buffer_.size()));
      if (got < 0) {
        int code = 0;
        const char* message = gzerror(file_, &code);
        throw FormatError(path_ + ":" + std::to_string(line_) + ": read error: " + message);
      }
      if (got == 0) {
        eof_ = true;
        return kEnd;
      }
      filled_ = static_cast<std::size_t>(got);
      position_ = 0;
    }
    return static_cast<unsigned char>(buffer_[position_++]);
  }

  std::string path_;
  gzFile file_ = nullptr;
  std::vector<char> buffer_;
  std::size_t position_ = 0;
  std::size_t filled_ = 0;
  bool eof_ = false;
  std::string token_;
  long line_ = 1;
  long token_line_ = 1;
  long token_number_ = 0;
};

QpseqReader::QpseqReader(const std::string& path) : path_(path), tokens_(std::make_unique<Tokenizer>(path)) {
  tokens_->expect_keyword("qpseq");
  const int version = tokens_->count("a format version");
  if (version != 1) tokens_->fail("format version 1", std::to_string(version));
}

QpseqReader::~QpseqReader() = default;

bool QpseqReader::next(QpProblem& problem) {
  Tokenizer& in = *tokens_;
  const std::string& head = in.next();
  if (head.empty()) return false;
  if (head != "QP") in.fail("'QP' (start of a problem) or end of file", head);
  const int n = in.count("the number of variables n");
  const int m = in.count("the number of rows m");
  if (n == 0) in.fail("n >= 1", "0");

  problem.index = problems_read_;
  problem.n = n;
  problem.m = m;
  const auto read_vector = [&in](const char* keyword, Eigen::VectorXd& v, int size) {
    in.expect_keyword(keyword);
    v.resize(size);
    const std::string what = std::string("a number of '") + keyword + "'";
    for (int i = 0; i < size; ++i) v[i] = in.number(what.c_str());
  };
  in.expect_keyword("H");
  problem.H.resize(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) problem.H(i, j) = in.number("a number of 'H'");
  read_vector("g", problem.g, n);
  read_vector("lb", problem.lb, n);
  read_vector("ub", problem.ub, n);
  in.expect_keyword("A");
  problem.A.resize(m, n);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < n; ++j) problem.A(i, j) = in.number("a number of 'A'");
  read_vector("lbA", problem.lbA, m);
  read_vector("ubA", problem.ubA, m);
  const std::string& after = in.next();
  if (after == "x") {
    problem.has_reference = true;
    problem.x_reference.resize(n);
    for (int i = 0; i < n; ++i) problem.x_reference[i] = in.number("a number of 'x'");
    in.expect_keyword("END");
  } else if (after == "END") {
    problem.has_reference = false;
    problem.x_reference.resize(0);
  } else {
    in.fail("'x' or 'END'", after);
  }
  ++problems_read_;
  return true;
}

std::vector<QpProblem> read_qpseq_file(const std::string& path) {
  QpseqReader reader(path);
  std::vector<QpProblem> problems;
  QpProblem problem;
  while (reader.next(problem)) problems.push_back(std::move(problem));
  return problems;
}

double objective(const QpProblem& problem, const Eigen::VectorXd& x) {
  return 0.5 * x.dot(problem.H * x) + problem.g.dot(x);
}

double max_scaled_violation(const QpProblem& problem, const Eigen::VectorXd& x) {
  double worst = 0.0;
  const auto consider = [&worst](double value, double lower, double upper) {
    if (lower - value > 0.0) worst = std::max(worst, (lower - value) / std::max(1.0, std::abs(lower)));
    if (value - upper > 0.0) worst = std::max(worst, (value - upper) / std::max(1.0, std::abs(upper)));
  };
  for (int j = 0; j < problem.n; ++j) consider(x[j], problem.lb[j], problem.ub[j]);
  for (int i = 0; i < problem.m; ++i) {
    const double norm = problem.A.row(i).norm();
    const double value = problem.A.row(i).dot(x);
    if (norm > 0.0) {
      consider(value / norm, problem.lbA[i] / norm, problem.ubA[i] / norm);
    } else {
      consider(0.0, problem.lbA[i], problem.ubA[i]);
    }
  }
  return worst;
}

}  // namespace gpmpc::qpseq
