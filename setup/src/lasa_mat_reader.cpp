#include <algorithm>
#include <cstdlib>
#include <memory>
#include <sstream>

#include <matio.h>

#include "gpmpc/setup/demonstration_readers.hpp"

namespace gpmpc::setup {
namespace {

[[noreturn]] void fail(const std::filesystem::path& file, const std::string& what) {
  throw DemonstrationReadError(file.string() + ": " + what);
}

struct MatCloser {
  void operator()(mat_t* m) const noexcept { Mat_Close(m); }
};
struct VarFreer {
  void operator()(matvar_t* v) const noexcept { Mat_VarFree(v); }
};

std::size_t element_count(const matvar_t* v) {
  std::size_t n = 1;
  for (int d = 0; d < v->rank; ++d) n *= v->dims[d];
  return n;
}

// A real double matrix of the given rows (columns any), as a pointer to its
// column-major data.
const double* real_matrix(const std::filesystem::path& file, const matvar_t* v, const std::string& what,
                          std::size_t rows, std::size_t& columns) {
  if (v == nullptr) fail(file, what + " is missing");
  if (v->class_type != MAT_C_DOUBLE || v->isComplex || v->rank != 2 || v->data == nullptr)
    fail(file, what + " is not a real double matrix");
  if (v->dims[0] != rows) {
    std::ostringstream m;
    m << what << " has " << v->dims[0] << " rows, expected " << rows;
    fail(file, m.str());
  }
  columns = v->dims[1];
  return static_cast<const double*>(v->data);
}

}  // namespace

core::DemonstrationSet read_lasa_mat(const std::filesystem::path& file) {
  std::unique_ptr<mat_t, MatCloser> mat(Mat_Open(file.string().c_str(), MAT_ACC_RDONLY));
  if (!mat) fail(file, "cannot be opened as a MAT file");
  std::unique_ptr<matvar_t, VarFreer> demos(Mat_VarRead(mat.get(), "demos"));
  if (!demos) fail(file, "has no variable 'demos'");
  if (demos->class_type != MAT_C_CELL) fail(file, "'demos' is not a cell array");

  core::DemonstrationSet set;
  set.name = file.stem().string();
  set.coordinate_names = {"x", "y"};
  set.position_unit = "mm";
  const std::size_t n = element_count(demos.get());
  if (n == 0) fail(file, "'demos' is empty");
  for (std::size_t i = 0; i < n; ++i) {
    const std::string where = "demos{" + std::to_string(i + 1) + "}";
    matvar_t* cell = Mat_VarGetCell(demos.get(), static_cast<int>(i));
    if (cell == nullptr || cell->class_type != MAT_C_STRUCT) fail(file, where + " is not a struct");
    std::size_t pos_columns = 0, t_columns = 0;
    const double* pos = real_matrix(file, Mat_VarGetStructFieldByName(cell, "pos", 0), where + ".pos", 2, pos_columns);
    const double* t = real_matrix(file, Mat_VarGetStructFieldByName(cell, "t", 0), where + ".t", 1, t_columns);
    if (pos_columns != t_columns) {
      std::ostringstream m;
      m << where << ".pos has " << pos_columns << " samples but .t has " << t_columns;
      fail(file, m.str());
    }
    core::Demonstration demo;
    demo.times_s.assign(t, t + t_columns);
    demo.positions.assign(2, std::vector<double>(pos_columns));
    for (std::size_t k = 0; k < pos_columns; ++k) {
      demo.positions[0][k] = pos[2 * k];
      demo.positions[1][k] = pos[2 * k + 1];
    }
    set.demos.push_back(std::move(demo));
  }
  try {
    core::validate(set);
  } catch (const std::exception& e) {
    fail(file, e.what());
  }
  return set;
}

std::vector<std::string> lasa_shapes(const std::filesystem::path& directory) {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(directory, ec))
    if (entry.is_regular_file() && entry.path().extension() == ".mat") names.push_back(entry.path().stem().string());
  if (ec) throw DemonstrationReadError(directory.string() + ": cannot be listed (" + ec.message() + ")");
  std::sort(names.begin(), names.end());
  return names;
}

std::filesystem::path default_lasa_directory() {
  if (const char* dir = std::getenv("GPMPC_LASA_DIR"); dir != nullptr && *dir != '\0') return dir;
  return GPMPC_DEFAULT_LASA_DIR;
}

}  // namespace gpmpc::setup
