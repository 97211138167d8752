#pragma once
// What `hmcrad view` puts in its page: the solution as the browser draws it. Per leaf its quad in the
// world with the leaf's radiance (constant), irradiance and standard error (for picking); the
// T-vertex-free triangulation with per-vertex radiance (interpolated); the leaf edges (mesh); the
// lights as emitters; the glass spheres; the scene's camera; the exposure and the tone curve, so that
// the page's first picture is `hmcrad render`'s of the same camera.
#include <optional>
#include <string>

#include "hmcrad/io/image.hpp"
#include "hmcrad/solution.hpp"

namespace hmcrad {

struct ViewOptions {
  std::optional<double> exposure_stops;  // empty: automatic over the interpolated radiance
  ToneCurve curve = ToneCurve::aces;
};

// The page's data as a JavaScript file assigning one object to window.HMCRAD_SCENE (a script, not
// JSON fetched at run time, so that the page also works from file://).
std::string viewer_data_script(const Solution& solution, const ViewOptions& options, const std::string& title);

}  // namespace hmcrad
