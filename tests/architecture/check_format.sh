#!/usr/bin/env bash
# Every C++ file of the tree laid out by its .clang-format (Google style,
# 120 columns): lists the files `clang-format -i` would change and exits 1
# if there are any. Fix them with
#   clang-format-14 -i $(git ls-files '*.cpp' '*.hpp' '*.h')
#
# Usage: check_format.sh ROOT [CLANG_FORMAT]   (default clang-format-14)
#        check_format.sh --self-test ROOT [CLANG_FORMAT]
#          a scratch tree with ROOT's .clang-format and one misformatted
#          file must fail the check
set -euo pipefail
if [ "$1" = --self-test ]; then
  scratch=$(mktemp -d)
  trap 'rm -rf "$scratch"' EXIT
  cp "$2/.clang-format" "$scratch/"
  mkdir -p "$scratch/core"
  printf 'int  f( int x ){return x;}\n' > "$scratch/core/misformatted.cpp"
  if "$0" "$scratch" "${3:-clang-format-14}" > "$scratch/out.txt"; then
    echo "self-test: a misformatted file passed"
    exit 1
  fi
  grep -q 'core/misformatted.cpp' "$scratch/out.txt" || { echo "self-test: the file was not named"; exit 1; }
  echo "self-test: the misformatted file was reported"
  exit 0
fi
root=$1
clang_format=${2:-clang-format-14}
cd "$root"
folders=()
for folder in core setup daemon sim experiment lcmtypes tools tests fuzz; do
  [ -d "$folder" ] && folders+=("$folder")
done
files=()
while IFS= read -r -d '' file; do
  files+=("$file")
done < <(find "${folders[@]}" -type f \( -name '*.cpp' -o -name '*.hpp' -o -name '*.h' \) -print0 | sort -z)
# With no file, clang-format would read standard input instead.
if [ ${#files[@]} -eq 0 ]; then
  echo "no C++ file under ${folders[*]:-$root}"
  exit 0
fi
# One call for every file (a call per file took some 20 s of CPU): it names
# each file it would change in "FILE:LINE:COL: error: code should be
# clang-formatted" lines.
status=0
report=$("$clang_format" --dry-run --Werror "${files[@]}" 2>&1 > /dev/null) || status=$?
unformatted=()
while IFS= read -r file; do
  [ -n "$file" ] && unformatted+=("$file")
done < <(sed -nE 's/^(.*):[0-9]+:[0-9]+: error: code should be clang-formatted.*/\1/p' <<< "$report" | sort -u)
if [ "$status" -ne 0 ] && [ ${#unformatted[@]} -eq 0 ]; then
  printf '%s\n' "$report" >&2
  echo "$clang_format failed (exit $status) without naming a file" >&2
  exit 2
fi
if [ ${#unformatted[@]} -gt 0 ]; then
  printf '%s: not laid out by .clang-format\n' "${unformatted[@]}"
  echo "${#unformatted[@]} file(s) to format: $clang_format -i FILE..."
  exit 1
fi
echo "every C++ file is laid out by .clang-format"
