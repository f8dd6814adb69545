#include "artrack/render/composite.hpp"

#include <algorithm>
#include <opencv2/core/hal/intrin.hpp>

namespace artrack::render {

void composite(cv::Mat& frame_bgr, const std::uint8_t* overlay_rgba) {
  composite(frame_bgr, overlay_rgba, cv::Rect(0, 0, frame_bgr.cols, frame_bgr.rows));
}

void composite(cv::Mat& frame_bgr, const std::uint8_t* overlay_rgba, const cv::Rect& region) {
  CV_Assert(frame_bgr.type() == CV_8UC3);
  const int w = frame_bgr.cols;
  const cv::Rect r = region & cv::Rect(0, 0, frame_bgr.cols, frame_bgr.rows);
  for (int y = r.y; y < r.y + r.height; ++y) {
    std::uint8_t* dst = frame_bgr.ptr<std::uint8_t>(y) + static_cast<size_t>(r.x) * 3;
    const std::uint8_t* src =
        overlay_rgba + (static_cast<size_t>(y) * w + static_cast<size_t>(r.x)) * 4;
    int x = 0;
#if CV_SIMD128
    // Sixteen pixels at a time, the same arithmetic: (v + 127) / 255 as (t + 1 + (t >> 8)) >> 8
    // with t = v + 127 (exact for every t up to 65152, the largest here), min(255, .) as a
    // saturating add, and a transparent pixel's frame kept as it was.
    const cv::v_uint16x8 k127 = cv::v_setall_u16(127), k1 = cv::v_setall_u16(1);
    const cv::v_uint8x16 k255 = cv::v_setall_u8(255), zero = cv::v_setzero_u8();
    auto keep_of = [&](const cv::v_uint8x16& d, const cv::v_uint16x8& keep_lo,
                       const cv::v_uint16x8& keep_hi) {
      cv::v_uint16x8 lo, hi;
      cv::v_expand(d, lo, hi);
      lo = lo * keep_lo + k127;
      hi = hi * keep_hi + k127;
      lo = (lo + k1 + (lo >> 8)) >> 8;
      hi = (hi + k1 + (hi >> 8)) >> 8;
      return cv::v_pack(lo, hi);
    };
    for (; x + 16 <= r.width; x += 16, dst += 48, src += 64) {
      cv::v_uint8x16 sr, sg, sb, sa, db, dg, dr;
      cv::v_load_deinterleave(src, sr, sg, sb, sa);
      cv::v_load_deinterleave(dst, db, dg, dr);
      const cv::v_uint8x16 keep = k255 - sa;
      cv::v_uint16x8 keep_lo, keep_hi;
      cv::v_expand(keep, keep_lo, keep_hi);
      const cv::v_uint8x16 clear = sa == zero;
      const cv::v_uint8x16 ob = cv::v_select(clear, db, sb + keep_of(db, keep_lo, keep_hi));
      const cv::v_uint8x16 og = cv::v_select(clear, dg, sg + keep_of(dg, keep_lo, keep_hi));
      const cv::v_uint8x16 orr = cv::v_select(clear, dr, sr + keep_of(dr, keep_lo, keep_hi));
      cv::v_store_interleave(dst, ob, og, orr);
    }
#endif
    for (; x < r.width; ++x, dst += 3, src += 4) {
      const unsigned a = src[3];
      if (a == 0) continue;  // most of the frame: nothing drawn
      const unsigned keep = 255 - a;
      // Premultiplied source: out = src + (1 - a) dst, rounded.
      dst[0] = static_cast<std::uint8_t>(std::min(255u, src[2] + (dst[0] * keep + 127) / 255));
      dst[1] = static_cast<std::uint8_t>(std::min(255u, src[1] + (dst[1] * keep + 127) / 255));
      dst[2] = static_cast<std::uint8_t>(std::min(255u, src[0] + (dst[2] * keep + 127) / 255));
    }
  }
}

}  // namespace artrack::render
