// Our own reader of the calibration files OpenCV's FileStorage writes (YAML and XML), for the
// fields a calibration needs. Why not FileStorage itself: under fuzzing its parser threw
// std::length_error on NUL bytes, allocated 48 GB for "rows: s", and on a 114-byte YAML file
// (indented matrix fields after a comment, then a broken flow sequence: the corpus file
// tests/fuzz/corpus/calibration/found_parser_hang.yml) never returned. This reader is one
// linear pass over the text: every input ends, quickly, in entries or in an error that names
// the line.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace artrack::detect::calibration_text {

// One top-level entry: a scalar ("640", "\"a string\"", a flow "[ ... ]" as written), or a
// block (YAML mapping under the key, XML element with child elements) whose direct children
// are kept as text by name. Deeper levels are skipped.
struct Entry {
  int line = 0;
  std::string scalar;
  bool is_block = false;
  std::string type;  // "opencv-matrix" from YAML's !!opencv-matrix or XML's type_id
  struct Child {
    int line = 0;
    std::string text;
  };
  std::map<std::string, Child> children;
};

struct Document {
  bool xml = false;  // numbers in XML data are space-separated; in YAML a "[a, b]" sequence
  std::map<std::string, Entry> entries;
};

// YAML (OpenCV's "%YAML:1.0" flavour) or XML ("<opencv_storage>"), chosen by the first
// non-blank character. Nullopt and "line N: reason" in *error on malformed text or a key
// given twice.
std::optional<Document> parse(const std::string& text, std::string* error);

// An opencv-matrix entry: its header and numbers (row-major; "nan"/"inf" as written). Nullopt
// and "line N: reason" when it is not one (not a block, rows/cols not integers, dt of more than
// one channel, a value that is not a number, data not rows x cols numbers, rows or cols outside
// 1..max_side).
struct Matrix {
  int rows = 0;
  int cols = 0;
  std::vector<double> data;
};
std::optional<Matrix> matrix(const Document& doc, const Entry& entry, int max_side,
                             std::string* error);

// An integer scalar; nullopt when the entry is not one.
std::optional<long long> integer(const Entry& entry);

}  // namespace artrack::detect::calibration_text
