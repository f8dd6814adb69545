// How the stages of a run are driven: one frame at a time on the calling thread, or pipelined:
// decode -> detect (kDetectWorkers workers on consecutive frames) -> pose + render + composite
// (one thread, in frame order) -> the sink (the calling thread), with bounded queues between
// them so that both cores stay busy and memory stays flat.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "pipeline/frame_source.hpp"
#include "pipeline/stages.hpp"

namespace artrack::app {

struct Stages {
  std::vector<DetectStage> detect;  // one per detection worker (the first when sequential)
  OrderedPoseStage& pose;
  RenderStage& render;
};

struct RunControl {
  bool pipelined = true;
  int queue_capacity = 4;
  std::function<bool()> stop;  // true: no further frame is decoded
};

// Every frame of `frames` through the stages, handed to `sink` in frame order on the calling
// thread (skipped frames too, unprocessed). False and `failure` when the renderer could not
// start (no frame is processed then).
bool run_stages(Stages& stages, FrameSource& frames, const RunControl& control,
                const std::function<void(FrameRecord&)>& sink, std::string* failure);

}  // namespace artrack::app
