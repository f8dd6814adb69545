#include "artrack/detect/video_source.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cstdio>
#include <cctype>
#include <filesystem>
#include <new>
#include <optional>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <vector>

#include "artrack/detect/input_file.hpp"

namespace artrack::detect {

namespace {

namespace fs = std::filesystem;

// Whether an existing path is anything but a regular file (after symlinks): a FIFO, a device,
// a socket. Such a path is never opened (it would block, or never end).
bool is_special(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode) && !S_ISDIR(st.st_mode);
}

bool is_image_file(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tif" ||
         ext == ".tiff" || ext == ".pgm" || ext == ".ppm";
}

void to_bgr(cv::Mat& frame) {
  if (frame.channels() == 1) cv::cvtColor(frame, frame, cv::COLOR_GRAY2BGR);
  if (frame.channels() == 4) cv::cvtColor(frame, frame, cv::COLOR_BGRA2BGR);
}

class ImageListSource final : public VideoSource {
 public:
  ImageListSource(std::vector<std::string> files, double fps)
      : files_(std::move(files)), fps_(fps) {}
  ReadStatus read(cv::Mat& frame) override {
    if (next_ >= files_.size()) return ReadStatus::end;
    current_ = files_[next_++];
    // Read through the checked path: a file replaced by a FIFO since the listing is skipped,
    // not waited on, and a header declaring more than kMaxFrameSide a side is not decoded.
    std::string bytes, why;
    if (!read_regular_file(current_, kMaxImageFileBytes, &bytes, &why)) return ReadStatus::corrupt;
    bool out_of_memory = false;
    frame = decode_image_checked(bytes, cv::IMREAD_COLOR, kMaxFrameSide, &why, &out_of_memory);
    // A frame the machine had no memory for is not a corrupt frame to skip: the run fails.
    if (out_of_memory) throw std::bad_alloc();
    if (frame.empty()) return ReadStatus::corrupt;
    to_bgr(frame);
    return ReadStatus::frame;
  }
  double fps() const override { return fps_; }
  long frame_count_hint() const override { return static_cast<long>(files_.size()); }
  std::string current_name() const override { return current_; }

 private:
  std::vector<std::string> files_;
  size_t next_ = 0;
  double fps_;
  std::string current_;
};

class VideoFileSource final : public VideoSource {
 public:
  VideoFileSource(std::unique_ptr<cv::VideoCapture> capture, std::string path)
      : capture_(std::move(capture)), path_(std::move(path)) {
    fps_ = capture_->get(cv::CAP_PROP_FPS);
    if (!(fps_ > 0 && fps_ < 1000)) fps_ = 30.0;
  }
  ReadStatus read(cv::Mat& frame) override {
    ++index_;
    // grab() fails at the end of the stream; a packet that grabs but does not decode is a
    // corrupt frame, skipped.
    if (!capture_->grab()) return ReadStatus::end;
    if (!capture_->retrieve(frame) || frame.empty()) return ReadStatus::corrupt;
    to_bgr(frame);
    return ReadStatus::frame;
  }
  double fps() const override { return fps_; }
  long frame_count_hint() const override {
    const double n = capture_->get(cv::CAP_PROP_FRAME_COUNT);
    return n > 0 ? static_cast<long>(n) : -1;
  }
  std::string current_name() const override {
    return path_ + " frame " + std::to_string(index_ - 1);
  }

 private:
  std::unique_ptr<cv::VideoCapture> capture_;
  std::string path_;
  double fps_ = 30.0;
  long index_ = 0;
};

// A printf-style image sequence, parsed here rather than handed to printf (a user's path is not
// a format string): exactly one integer conversion %d, %i or %u, optionally zero-padded to a
// width (%04d), and %% for a literal percent sign; anything else is not a sequence.
struct SequencePattern {
  std::string prefix, suffix;
  int width = 0;
  bool zero_pad = false;
  std::string at(long index) const {
    std::string number = std::to_string(index);
    if (static_cast<int>(number.size()) < width)
      number.insert(0, static_cast<size_t>(width) - number.size(), zero_pad ? '0' : ' ');
    return prefix + number + suffix;
  }
};

std::optional<SequencePattern> parse_sequence_pattern(const std::string& path, std::string* why) {
  SequencePattern p;
  int conversions = 0;
  std::string* out = &p.prefix;
  for (size_t i = 0; i < path.size(); ++i) {
    if (path[i] != '%') {
      *out += path[i];
      continue;
    }
    if (i + 1 < path.size() && path[i + 1] == '%') {
      *out += '%';
      ++i;
      continue;
    }
    size_t j = i + 1;
    if (j < path.size() && path[j] == '0') p.zero_pad = true, ++j;
    const size_t digits = j;
    while (j < path.size() && std::isdigit(static_cast<unsigned char>(path[j]))) ++j;
    if (j - digits > 2) {
      *why = "a sequence's field width is at most 99";
      return std::nullopt;
    }
    if (j > digits) p.width = std::stoi(path.substr(digits, j - digits));
    if (j >= path.size() || (path[j] != 'd' && path[j] != 'i' && path[j] != 'u')) {
      *why = "not a sequence pattern: only one integer conversion (%d, %04d, ...) and %% are "
             "allowed";
      return std::nullopt;
    }
    if (++conversions > 1) {
      *why = "a sequence pattern holds exactly one integer conversion (%d, %04d, ...)";
      return std::nullopt;
    }
    out = &p.suffix;
    i = j;
  }
  if (conversions == 0) {
    *why = "a sequence pattern needs one integer conversion (%d, %04d, ...)";
    return std::nullopt;
  }
  return p;
}

}  // namespace

std::unique_ptr<VideoSource> open_video_source(const std::string& path, std::string* error,
                                               double sequence_fps) {
  auto fail = [&](const std::string& why) -> std::unique_ptr<VideoSource> {
    if (error) *error = path + ": " + why;
    return nullptr;
  };
  std::error_code ec;
  // A path with '%' is a sequence pattern unless a file of that very name exists.
  if (path.find('%') != std::string::npos && !fs::exists(path, ec)) {
    std::string why;
    const auto pattern = parse_sequence_pattern(path, &why);
    if (!pattern) return fail(why);
    // Frames from index 0 (or 1) until the first missing file.
    std::vector<std::string> files;
    for (long start : {0L, 1L}) {
      for (long i = start; i < kMaxSequenceFrames; ++i) {
        std::string name = pattern->at(i);
        if (!fs::exists(name, ec)) break;
        if (is_special(name)) return fail(name + ": not a regular file; only files are read");
        files.push_back(std::move(name));
      }
      if (!files.empty()) break;
    }
    if (files.empty()) return fail("no file matches the sequence pattern (from index 0 or 1)");
    return std::make_unique<ImageListSource>(std::move(files), sequence_fps);
  }
  if (!fs::exists(path, ec)) return fail("no such file or directory");
  if (is_special(path)) return fail("not a regular file (a FIFO or a device); only files are read");
  if (fs::is_directory(path, ec)) {
    std::vector<std::string> files;
    for (const auto& entry : fs::directory_iterator(path, ec))
      if (entry.is_regular_file() && is_image_file(entry.path())) files.push_back(entry.path());
    std::sort(files.begin(), files.end());
    if (files.empty()) return fail("directory holds no image files");
    return std::make_unique<ImageListSource>(std::move(files), sequence_fps);
  }
  if (is_image_file(path)) {
    std::string bytes, why;
    if (!read_regular_file(path, kMaxImageFileBytes, &bytes, &why) ||
        decode_image_checked(bytes, cv::IMREAD_UNCHANGED, kMaxFrameSide, &why).empty())
      return fail(why);
    return std::make_unique<ImageListSource>(std::vector<std::string>{path}, sequence_fps);
  }
  auto capture = std::make_unique<cv::VideoCapture>(path, cv::CAP_FFMPEG);
  if (!capture->isOpened()) return fail("cannot open as a video (not a video file, or corrupt)");
  return std::make_unique<VideoFileSource>(std::move(capture), path);
}

}  // namespace artrack::detect
