#include "artrack/detect/input_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstring>
#include <new>
#include <opencv2/imgcodecs.hpp>

namespace artrack::detect {

namespace {

const char* kind_of(mode_t mode) {
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISDIR(mode)) return "a folder";
  if (S_ISCHR(mode) || S_ISBLK(mode)) return "a device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a plain file";
}

unsigned be16(const std::string& b, size_t at) {
  return (static_cast<unsigned char>(b[at]) << 8) | static_cast<unsigned char>(b[at + 1]);
}
unsigned long be32(const std::string& b, size_t at) {
  return (static_cast<unsigned long>(be16(b, at)) << 16) | be16(b, at + 2);
}
unsigned le16(const std::string& b, size_t at) {
  return (static_cast<unsigned char>(b[at + 1]) << 8) | static_cast<unsigned char>(b[at]);
}
long le32(const std::string& b, size_t at) {
  const unsigned long u = (static_cast<unsigned long>(le16(b, at + 2)) << 16) | le16(b, at);
  return static_cast<long>(static_cast<int32_t>(static_cast<uint32_t>(u)));
}

cv::Size clamp_size(unsigned long w, unsigned long h) {
  // Sides beyond int are reported as INT_MAX: refused by any limit.
  const auto side = [](unsigned long v) {
    return static_cast<int>(std::min<unsigned long>(v, 0x7fffffffUL));
  };
  return {side(w), side(h)};
}

std::optional<cv::Size> jpeg_size(const std::string& b) {
  size_t at = 2;
  while (at + 4 <= b.size()) {
    if (static_cast<unsigned char>(b[at]) != 0xFF) return std::nullopt;
    const unsigned char marker = static_cast<unsigned char>(b[at + 1]);
    if (marker == 0xFF) {  // fill byte
      ++at;
      continue;
    }
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD9)) {  // no length
      at += 2;
      continue;
    }
    const unsigned length = be16(b, at + 2);
    const bool sof = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 &&
                     marker != 0xCC;
    if (sof) {
      if (at + 9 > b.size()) return std::nullopt;
      return clamp_size(be16(b, at + 7), be16(b, at + 5));
    }
    if (length < 2) return std::nullopt;
    at += 2 + length;
  }
  return std::nullopt;
}

std::optional<cv::Size> pnm_size(const std::string& b) {
  // "P5 <w> <h> ..." with '#' comments between the words.
  size_t at = 2;
  unsigned long v[2] = {0, 0};
  for (int k = 0; k < 2; ++k) {
    while (at < b.size() && (std::isspace(static_cast<unsigned char>(b[at])) || b[at] == '#')) {
      if (b[at] == '#')
        while (at < b.size() && b[at] != '\n') ++at;
      else
        ++at;
    }
    const size_t start = at;
    while (at < b.size() && std::isdigit(static_cast<unsigned char>(b[at])) && at - start < 10)
      v[k] = v[k] * 10 + static_cast<unsigned long>(b[at++] - '0');
    if (at == start) return std::nullopt;
  }
  return clamp_size(v[0], v[1]);
}

}  // namespace

bool read_regular_file(const std::string& path, size_t max_bytes, std::string* bytes,
                       std::string* why) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) {
    *why = std::string("cannot open: ") + std::strerror(errno);
    return false;
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    *why = std::string("not a regular file (") + kind_of(st.st_mode) + "); only files are read";
    ::close(fd);
    return false;
  }
  if (static_cast<unsigned long long>(st.st_size) > max_bytes) {
    *why = "larger than " + std::to_string(max_bytes / (1024 * 1024)) + " MB (" +
           std::to_string(st.st_size) + " bytes)";
    ::close(fd);
    return false;
  }
  bytes->clear();
  bytes->reserve(static_cast<size_t>(st.st_size));
  char buffer[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      *why = std::string("cannot read: ") + std::strerror(errno);
      ::close(fd);
      return false;
    }
    if (n == 0) break;
    // A file that grows while it is read is still capped.
    if (bytes->size() + static_cast<size_t>(n) > max_bytes) {
      *why = "larger than " + std::to_string(max_bytes / (1024 * 1024)) + " MB";
      ::close(fd);
      return false;
    }
    bytes->append(buffer, static_cast<size_t>(n));
  }
  ::close(fd);
  return true;
}

std::optional<cv::Size> image_header_size(const std::string& b) {
  if (b.size() >= 24 && b.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0 && b.compare(12, 4, "IHDR") == 0)
    return clamp_size(be32(b, 16), be32(b, 20));
  if (b.size() >= 4 && static_cast<unsigned char>(b[0]) == 0xFF &&
      static_cast<unsigned char>(b[1]) == 0xD8)
    return jpeg_size(b);
  if (b.size() >= 26 && b[0] == 'B' && b[1] == 'M') {
    const long w = le32(b, 18), h = le32(b, 22);
    return clamp_size(static_cast<unsigned long>(std::labs(w)),
                      static_cast<unsigned long>(std::labs(h)));
  }
  if (b.size() >= 10 && (b.compare(0, 6, "GIF87a") == 0 || b.compare(0, 6, "GIF89a") == 0))
    return clamp_size(le16(b, 6), le16(b, 8));
  if (b.size() >= 3 && b[0] == 'P' && b[1] >= '1' && b[1] <= '6') return pnm_size(b);
  return std::nullopt;
}

cv::Mat decode_image_checked(const std::string& bytes, int flags, int max_side, std::string* why,
                             bool* out_of_memory) {
  if (out_of_memory) *out_of_memory = false;
  const auto limit = [&](cv::Size s) {
    if (s.width <= max_side && s.height <= max_side) return true;
    *why = "the image is " + std::to_string(s.width) + "x" + std::to_string(s.height) +
           " pixels, more than " + std::to_string(max_side) + " a side";
    return false;
  };
  if (const auto declared = image_header_size(bytes); declared && !limit(*declared)) return {};
  try {
    const cv::Mat raw(1, static_cast<int>(bytes.size()), CV_8UC1,
                      const_cast<char*>(bytes.data()));
    cv::Mat image = cv::imdecode(raw, flags);
    if (image.empty()) {
      *why = "cannot decode the image";
      return {};
    }
    if (!limit(image.size())) return {};
    return image;
  } catch (const cv::Exception& e) {
    const bool no_memory = e.code == cv::Error::StsNoMem;
    if (out_of_memory) *out_of_memory = no_memory;
    *why = (no_memory ? "out of memory decoding the image: " : "cannot decode the image: ") + e.err;
  } catch (const std::bad_alloc&) {
    if (out_of_memory) *out_of_memory = true;
    *why = "out of memory decoding the image";
  }
  return {};
}

}  // namespace artrack::detect
