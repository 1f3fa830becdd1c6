#!/usr/bin/env bash
# The Java side of the message types, as lcm-spy sees it:
#   1. the launcher refuses to start, saying "build first", without the jar;
#   2. the types jar holds exactly the pinned types (one class each);
#   3. on the launcher's class path each class has the pinned LCM_FINGERPRINT
#      and lcm-spy's type database finds it (CheckSpyTypes.java);
#   4. each class decodes, as lcm-spy does, what the C++ type encodes: a
#      sample of every type written by lcm_log_probe, compared field by
#      field (CheckSpyTypes.java --decode).
# Usage: check_types_jar.sh LAUNCHER TYPES_JAR PINS_FILE CHECK_JAVA_SOURCE LCM_LOG_PROBE
set -euo pipefail
launcher="$1" types_jar="$(realpath "$2")" pins="$3" check_source="$4" probe="$5"

work_dir="$(mktemp -d)"
trap 'rm -rf "$work_dir"' EXIT
fail() { echo "FAIL $*" >&2; exit 1; }

# 1. A missing jar is a clear error, not an lcm-spy that decodes nothing.
if GPMPC_LCMTYPES_JAR="$work_dir/missing.jar" "$launcher" --print-classpath \
     >"$work_dir/out" 2>"$work_dir/err"; then
  fail "launcher started without the types jar"
fi
grep -q "build first" "$work_dir/err" || fail "launcher error does not say 'build first': $(cat "$work_dir/err")"
echo "ok   launcher refuses a missing jar"

# 2. Exactly the pinned classes, nothing more, nothing less.
classes=()
expected=()
while read -r name hex; do
  case "$name" in ''|'#'*) continue ;; esac
  classes+=("$name=$hex")
  expected+=("${name//.//}.class")
done <"$pins"
[ ${#classes[@]} -gt 0 ] || fail "no pins in $pins"
printf '%s\n' "${expected[@]}" | sort >"$work_dir/expected"
jar tf "$types_jar" | grep '\.class$' | sort >"$work_dir/actual"
diff -u "$work_dir/expected" "$work_dir/actual" >&2 || fail "classes in $types_jar differ from the pinned types"
echo "ok   $types_jar holds the ${#expected[@]} pinned classes"

# 3. Fingerprints, on the class path lcm-spy gets.
classpath="$("$launcher" --print-classpath)"
case ":$classpath:" in
  *":$types_jar:"*) ;;
  *) fail "launcher class path lacks the types jar: $classpath" ;;
esac
# 4. What C++ encodes, decoded by the Java classes.
mkdir "$work_dir/samples"
"$probe" samples "$work_dir/samples" || fail "lcm_log_probe could not write the C++ samples"
javac -encoding UTF-8 -d "$work_dir/classes" -cp "$classpath" "$check_source"
java -Djava.awt.headless=true -cp "$classpath:$work_dir/classes" CheckSpyTypes \
  --decode "$work_dir/samples" "${classes[@]}"
