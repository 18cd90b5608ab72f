#!/usr/bin/env bash
# Checks that every tracked C++ file is as clang-format leaves it (.clang-format at the root).
# `--fix` rewrites them instead. Used by test.sh, so CI refuses unformatted code.
# The style is pinned to Debian bookworm's clang-format 14: other majors break lines differently.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

fmt=""
for candidate in clang-format-14 clang-format; do
  if command -v "$candidate" >/dev/null; then fmt="$candidate"; break; fi
done
if [ -z "$fmt" ]; then
  echo "check_format: clang-format not found (scripts/setup.sh --format installs it)" >&2
  exit 1
fi
major="$("$fmt" --version | sed -E 's/.*version ([0-9]+).*/\1/')"
if [ "$major" != 14 ]; then
  echo "check_format: $fmt is version $major; the checked-in style is clang-format 14" >&2
  exit 1
fi

mapfile -t files < <(git ls-files -- '*.cpp' '*.hpp' '*.h' '*.cc')
if [ "${1:-}" = --fix ]; then
  "$fmt" -i -- "${files[@]}"
  echo "check_format: formatted ${#files[@]} files"
  exit 0
fi
# --dry-run --Werror names each file and line that differs and exits non-zero.
report="$(mktemp)"
trap 'rm -f "$report"' EXIT
if ! "$fmt" --dry-run --Werror -- "${files[@]}" 2> "$report"; then
  grep -E "^[^ ].*: error:" "$report" | cut -d: -f1 | sort -u | sed 's/^/  /' >&2
  echo "check_format: the files above differ from .clang-format; run scripts/check_format.sh --fix" >&2
  exit 1
fi
echo "check_format: ${#files[@]} files formatted"
