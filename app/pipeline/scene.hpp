// Scene files: the targets to track and the virtual objects drawn on them (JSON; the format is
// documented in docs/REFERENCE.md, "Scene files").
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "artrack/core/pose.hpp"
#include "artrack/detect/targets.hpp"
#include "artrack/render/renderer.hpp"
#include "artrack/track/tracking.hpp"

namespace artrack::app {

struct VirtualObject {
  enum class Kind { box, textured_quad };
  Kind kind = Kind::box;
  // The target it sits on: a target name, or "name/id" for one tag of a tag_family target
  // (plain "name" then means every tag of that family).
  std::string target;
  Pose target_from_object;
  render::BoxStyle box;          // box (its texture id is set when the renderer loads textures)
  std::string texture_path;      // absolute, or empty
  double width = 0, height = 0;  // textured_quad, centred on the object origin in its xy plane
  float opacity = 1.0f;
};

// A file the scene reads besides itself (a model, one of its includes, a texture), and the
// field that names it: an input no output may replace.
struct SceneFile {
  std::string field, path;
};

// One target of a scene: what it is (detection and pose) and how it is tracked.
struct SceneTarget {
  detect::TargetModel model;
  track::TrackingOptions tracking;
};

struct Scene {
  std::vector<SceneTarget> targets;
  std::vector<VirtualObject> objects;
  std::vector<SceneFile> files;

  // The targets' models, and their tracking options, in the scene's order (copies: for the
  // detect and track layers, which know no Scene).
  std::vector<detect::TargetModel> models() const;
  std::vector<track::TrackingOptions> tracking() const;
};

// What a caller of load_scene may ask and learn beyond the error's text.
struct SceneLoad {
  // Asked between the scene's targets and objects (each may read a model or decode a
  // texture); true stops the load (nullopt, `stopped`).
  std::function<bool()> stop;
  bool stopped = false;
  // The load failed for want of memory (a texture too large for what is free): the machine's
  // failure (exit 1), not the file's (exit 2).
  bool out_of_memory = false;
};

// Nullopt and "path: field: reason" on failure. Texture paths are resolved against the scene
// file's folder and must exist.
std::optional<Scene> load_scene(const std::string& path, std::string* error,
                                SceneLoad* load = nullptr);

// The scene `--tag-size` stands for: one tag_family target named after the family (each tag
// seen is its own target, `tag36h11/7`), every tag `size` wide, and a cube half that size
// standing on each tag so that the video shows the poses.
Scene tag_family_scene(const std::string& family, double size);

}  // namespace artrack::app
