#!/usr/bin/env bash
# Draws the libraries' link graph from CMake's --graphviz output (options in
# CMakeGraphVizOptions.cmake): docs/images/link-graph.svg, offline libraries shaded. Needs a
# configured build/ and Graphviz's `dot` (Debian's graphviz; not needed to build or test).
set -euo pipefail
cd "$(dirname "$0")/.."
out=build/graph
mkdir -p "$out"
cmake --graphviz="$out/deps.dot" build > /dev/null
# Stage names without the dancecraft_ prefix, no legend, runtime stages as plain boxes and the
# offline ones (*_train) shaded, the internal torch-module target dashed.
awk '/subgraph clusterLegend/ {skip = 1} skip && /^}/ {skip = 0; next} !skip' "$out/deps.dot" |
  sed -E -e 's/label = "dancecraft_([a-z_]+)\\n\(dancecraft::[a-z_]+\)"/label = "\1"/' \
         -e 's/shape = octagon/shape = box/' \
         -e 's/(label = "[a-z_]+_train"), shape = box/\1, shape = box, style = filled, fillcolor = "#f3d9b1"/' \
         -e 's/(label = "inbetween_internal"), shape = pentagon/\1, shape = box, style = dashed/' \
         -e 's/label = "dancecraft", shape = egg/label = "dancecraft (CLI)", shape = ellipse/' > "$out/deps-styled.dot"
dot -Tsvg "$out/deps-styled.dot" -o docs/images/link-graph.svg
echo "docs/images/link-graph.svg"
