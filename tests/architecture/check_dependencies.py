#!/usr/bin/env python3
"""The project's dependency directions, checked on its sources.

    core -> setup -> {daemon, sim, experiment} -> tools

- core includes only core (and the standard library and Eigen): no I/O
  header, no LCM, no setup, daemon, sim, experiment or tools;
- setup includes core, setup and the protocol constants of lcmtypes only;
- daemon and sim never include each other; neither includes experiment;
- experiment includes core, setup, sim, experiment and the LCM types;
- nothing outside tools/ includes a header of tools/;
- the daemon never sees the true arm: no source of daemon/ names the
  world (core::World, world.hpp, a configuration's .world) or builds a
  true arm's parameters (wam4_parameters, the built-in worlds);
- the tests' and fuzz targets' CMake files link libraries: they compile no
  other component's source and add no other component's folder to their
  include paths.

Usage: check_dependencies.py ROOT            check the tree at ROOT
       check_dependencies.py --self-test     check that every rule fires
Prints one line per violation (file:line: what) and exits 1 if any.
"""
import os
import re
import sys
import tempfile

COMPONENTS = ("core", "setup", "daemon", "sim", "experiment")
# The generated LCM message types are included as "gpmpc/<type>_t.hpp".
LCM_TYPE = re.compile(r"^gpmpc/[a-z0-9_]+_t\.hpp$")
ALLOWED = {
    "core": {"core"},
    "setup": {"core", "setup", "lcmtypes"},  # the default channel names
    "daemon": {"core", "setup", "daemon", "lcmtypes"},
    "sim": {"core", "setup", "sim", "lcmtypes"},
    "experiment": {"core", "setup", "sim", "experiment", "lcmtypes"},
}
# Headers that mean I/O, or a library core must not use.
CORE_FORBIDDEN_SYSTEM = re.compile(
    r"^(iostream|fstream|istream|ostream|cstdio|stdio\.h|filesystem|thread|mutex|"
    r"lcm/.*|toml\+\+/.*|matio\.h|spdlog/.*|nlohmann/.*|CLI/.*|zlib\.h|unistd\.h|sys/.*)$")
INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]')
SOURCE_SUFFIXES = (".cpp", ".hpp", ".h", ".cc")


def sources(root, folder):
    for dirpath, _, names in os.walk(os.path.join(root, folder)):
        for name in sorted(names):
            if name.endswith(SOURCE_SUFFIXES):
                yield os.path.join(dirpath, name)


def includes(path):
    with open(path, encoding="utf-8", errors="replace") as f:
        for number, line in enumerate(f, 1):
            m = INCLUDE.match(line)
            if m:
                yield number, m.group(1), m.group(2)


def component_of_include(name):
    if LCM_TYPE.match(name):
        return "lcmtypes"
    m = re.match(r"^gpmpc/([a-z_]+)/", name)
    if not m:
        return None
    return "lcmtypes" if m.group(1) == "lcm" else m.group(1)


def tools_headers(root):
    """Paths of tools' headers relative to their folders, e.g. 'lasa_command.hpp'."""
    found = set()
    for path in sources(root, "tools"):
        if path.endswith((".hpp", ".h")):
            found.add(os.path.basename(path))
    return found


def check_includes(root, problems):
    tool_headers = tools_headers(root)
    for component in COMPONENTS:
        for path in sources(root, component):
            rel = os.path.relpath(path, root)
            for number, kind, name in includes(path):
                where = f"{rel}:{number}"
                if kind == "<":
                    if component == "core" and CORE_FORBIDDEN_SYSTEM.match(name):
                        problems.append(f"{where}: core includes <{name}> (no I/O or outside library in core)")
                    continue
                target = component_of_include(name)
                if target is not None and target not in ALLOWED[component]:
                    problems.append(f"{where}: {component} includes \"{name}\" ({target} is not below {component})")
    # Nothing outside tools/ reaches into it, by a path or by its folder.
    for dirpath, _, names in os.walk(root):
        rel_dir = os.path.relpath(dirpath, root)
        top = rel_dir.split(os.sep)[0]
        if top in ("tools", "build", ".git") or top.startswith(("build", "out")):
            continue
        for name in sorted(names):
            if not name.endswith(SOURCE_SUFFIXES):
                continue
            path = os.path.join(dirpath, name)
            here = os.listdir(dirpath)
            for number, kind, included in includes(path):
                if kind != '"':
                    continue
                if included.startswith("tools/") or "/tools/" in included:
                    problems.append(f"{os.path.relpath(path, root)}:{number}: includes \"{included}\" of tools/")
                elif "/" not in included and included in tool_headers and included not in here:
                    problems.append(f"{os.path.relpath(path, root)}:{number}: includes \"{included}\", a header of tools/")


# What would hand the daemon the true arm instead of the skill's model.
TRUE_ARM = re.compile(r"\bWorld\b|\.world\b|skill/world\.hpp|\bwam4_parameters\b|\b[a-z_]+_world\s*\(")


def check_daemon_blind_to_truth(root, problems):
    for path in sources(root, "daemon"):
        rel = os.path.relpath(path, root)
        with open(path, encoding="utf-8", errors="replace") as f:
            for number, line in enumerate(f, 1):
                m = TRUE_ARM.search(line)
                if m:
                    problems.append(f"{rel}:{number}: the daemon names the true arm ({m.group(0).strip()}); "
                                    "it controls with the skill's model only")


CMAKE_SOURCE_OF_COMPONENT = re.compile(
    r"\$\{(?:PROJECT|CMAKE)_SOURCE_DIR\}/(core|setup|daemon|sim|experiment|tools|lcmtypes)/[^\s)]*\.(?:cpp|cc)\b")
CMAKE_INCLUDE_DIRS = re.compile(r"target_include_directories\s*\(([^)]*)\)", re.S)
CMAKE_COMPONENT_DIR = re.compile(r"\$\{(?:PROJECT|CMAKE)_SOURCE_DIR\}/(core|setup|daemon|sim|experiment|tools)\b")


def check_cmake(root, problems):
    for folder in ("tests", "fuzz"):
        for dirpath, _, names in os.walk(os.path.join(root, folder)):
            for name in names:
                if name != "CMakeLists.txt":
                    continue
                path = os.path.join(dirpath, name)
                rel = os.path.relpath(path, root)
                text = open(path, encoding="utf-8").read()
                for m in CMAKE_SOURCE_OF_COMPONENT.finditer(text):
                    line = text.count("\n", 0, m.start()) + 1
                    problems.append(f"{rel}:{line}: compiles {m.group(1)}/'s source {m.group(0)}; link its library")
                for block in CMAKE_INCLUDE_DIRS.finditer(text):
                    for m in CMAKE_COMPONENT_DIR.finditer(block.group(1)):
                        line = text.count("\n", 0, block.start() + m.start()) + 1
                        problems.append(f"{rel}:{line}: adds {m.group(1)}/ to an include path; link its library")


def check(root):
    problems = []
    check_includes(root, problems)
    check_daemon_blind_to_truth(root, problems)
    check_cmake(root, problems)
    return problems


def self_test():
    """Each rule, broken once in a scratch tree, must be reported."""
    cases = {
        "core/src/a.cpp": '#include "gpmpc/setup/config.hpp"\n',
        "core/include/gpmpc/core/b.hpp": "#include <iostream>\n",
        "core/src/c.cpp": "#include <lcm/lcm-cpp.hpp>\n",
        "sim/main.cpp": '#include "gpmpc/daemon/control_loop.hpp"\n',
        "daemon/src/d.cpp": '#include "gpmpc/sim/simulator.hpp"\n',
        "daemon/src/e.cpp": '#include "gpmpc/experiment/metrics.hpp"\n',
        "setup/src/f.cpp": '#include "gpmpc/daemon/clock.hpp"\n',
        "daemon/src/j.cpp": "const auto& w = config.world;\n",
        "daemon/src/k.cpp": "auto truth = core::wam4_parameters();\n",
        "experiment/src/g.cpp": '#include "gpmpc/daemon/clock.hpp"\n',
        "tests/h.cpp": '#include "tool_only.hpp"\n',
        "tests/i.cpp": '#include "tools/x/tool_only.hpp"\n',
        "tests/CMakeLists.txt": "add_executable(t t.cpp ${PROJECT_SOURCE_DIR}/experiment/src/metrics.cpp)\n"
                                "target_include_directories(t PRIVATE ${PROJECT_SOURCE_DIR}/tools/x)\n",
    }
    allowed = {
        "core/src/ok.cpp": '#include "gpmpc/core/qp/active_set_qp.hpp"\n#include <vector>\n',
        "daemon/src/ok.cpp": '#include "gpmpc/setup/config.hpp"\n#include "gpmpc/arm_state_t.hpp"\n'
                             "const auto& model = config.skill.model;  // the world's arm, as modelled\n",
        "tools/x/tool_only.hpp": "#pragma once\n",
        "tools/x/main.cpp": '#include "tool_only.hpp"\n#include "gpmpc/experiment/metrics.hpp"\n',
    }
    with tempfile.TemporaryDirectory() as root:
        for rel, text in {**cases, **allowed}.items():
            os.makedirs(os.path.dirname(os.path.join(root, rel)), exist_ok=True)
            with open(os.path.join(root, rel), "w") as f:
                f.write(text)
        problems = check(root)
    missed = [rel for rel in cases if not any(p.startswith(rel + ":") for p in problems)]
    # tests/CMakeLists.txt plants two: a source and an include path.
    if sum(p.startswith("tests/CMakeLists.txt:") for p in problems) < 2:
        missed.append("tests/CMakeLists.txt (one of its two)")
    false = [p for p in problems if any(p.startswith(rel + ":") for rel in allowed)]
    for rel in missed:
        print(f"self-test: the violation in {rel} was not reported")
    for p in false:
        print(f"self-test: an allowed include was reported: {p}")
    if missed or false:
        return 1
    print(f"self-test: all {len(cases)} planted violations reported, no allowed include reported")
    return 0


def main(argv):
    if argv[1:] == ["--self-test"]:
        return self_test()
    if len(argv) != 2:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    problems = check(argv[1])
    for p in problems:
        print(p)
    if problems:
        print(f"{len(problems)} include(s) or link(s) against the project's dependency direction")
        return 1
    print("dependencies run one way: core -> setup -> {daemon, sim, experiment} -> tools")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
