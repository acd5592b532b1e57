#pragma once
// `stevedore segment` and `stevedore eval --method SEGMENTER` run in the sibling executable
// stevedore-segmenters (same directory as this one), so that the other commands do not load
// PCL's segmentation libraries at start (apps/stevedore/CMakeLists.txt).

namespace stevedore::cli {

/// Replaces this process by stevedore-segmenters running `command` with these arguments (the
/// ones after the command name). Returns only if that fails: then it has printed one line
/// ("stevedore <command>: cannot run ...") and the result is kExitInternal.
int RunInSegmentersBinary(const char* command, int argc, char** argv);

}  // namespace stevedore::cli
