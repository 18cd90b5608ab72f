// What every bench shares: the command line (CLI11, with --json), the run header (machine,
// commit, BLAS, threads) so that figures from two runs can be told apart, a JSON writer that
// puts that header into the output, and a table printer.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <variant>
#include <vector>

namespace dancecraft::bench {

// Where a run happened: enough to tell whether two runs' figures may be compared.
struct Header {
  std::string bench;
  std::string cpu;       // model name from /proc/cpuinfo
  unsigned cores = 0;    // hardware threads
  std::string commit;    // short sha of the source tree, "unknown" outside a checkout
  std::string blas;      // the libblas this process maps, else the system's choice
  unsigned threads = 1;  // threads the bench itself uses
};

Header make_header(std::string bench, unsigned threads);
nlohmann::json to_json(const Header& h);
// A few lines, then a blank one.
void print_header(const Header& h, std::FILE* out = stdout);

// The BLAS shared object mapped into this process ("openblas-pthread/libblas.so.3"), or
// "unknown" when none is (the bench links none, or links it statically).
std::string loaded_blas();

// A bench's command line: CLI11 with --json; each bench adds its own options to `app`.
class Cli {
 public:
  Cli(std::string name, std::string description);
  CLI::App app;
  bool json = false;

  // Parses argv. Empty: go on. Otherwise main returns it (0 after --help, 2 after a bad
  // command line, with CLI11's message on stderr).
  std::optional<int> parse(int argc, char** argv);

  // Makes the header; in table mode prints it. Call once the thread count is known.
  const Header& start(unsigned threads = 1);
  const Header& header() const { return header_; }

  // The result as JSON on stdout: an object gets "header" as a member, anything else is
  // wrapped as {"header": ..., "results": ...}.
  void write_json(nlohmann::json body, int indent = 2) const;

 private:
  std::string name_;
  Header header_;
  bool started_ = false;
};

// A plain-text table: text columns left-aligned, number columns right-aligned with a fixed
// number of digits after the point; each column as wide as its widest cell.
class Table {
 public:
  using Cell = std::variant<std::string, double>;
  Table& text(std::string header, int min_width = 0);
  Table& number(std::string header, int precision, int min_width = 0);
  // A column of `-` separators between groups of columns (" | ").
  Table& bar();
  void row(std::vector<Cell> cells);
  void print(std::FILE* out = stdout) const;

 private:
  struct Column {
    std::string header;
    int precision = -1;  // -1: text
    int min_width = 0;
    bool bar = false;
  };
  std::string cell_text(const Column& c, const Cell& v) const;
  std::vector<Column> columns_;
  std::vector<std::vector<Cell>> rows_;
};

}  // namespace dancecraft::bench
