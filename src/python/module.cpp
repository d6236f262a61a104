// The Python module `eigenskill` (pybind11, Debian's python3 and numpy): the skill model, its
// eigenspace and controller, the simulated cell and the servo loop. Images are numpy arrays of
// shape (H, W) or (H, W, C), uint8 or float32, read in place (no copy) whatever their strides;
// other dtypes are converted. Errors are Python exceptions with the library's messages, all
// derived from eigenskill.Error. fit, batch predict and evaluate release the GIL.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <initializer_list>
#include <sstream>

#include "eigenskill/collect.hpp"
#include "eigenskill/robot_program.hpp"
#include "eigenskill/servo.hpp"
#if EIGENSKILL_WITH_SIM
#include "eigenskill/sim.hpp"
#endif
#include "eigenskill/skill.hpp"

namespace py = pybind11;
using namespace eigenskill;

namespace {
// ---- numpy images ⇄ ImageView
// A view of a numpy image, and the array it views (kept alive while the view is used).
struct PyImage {
  py::array array;
  ImageView view;
};

// Numpy arrays are validated in their own width (py::ssize_t) before any cast to int: a shape of
// 2**32 + 192 once read as 192 (review 2), and a copy that fails (a huge broadcast view) is an
// error, not a null array.
constexpr py::ssize_t kMaxSide = py::ssize_t{1} << 20;       // pixels per image side
constexpr py::ssize_t kMaxBatch = py::ssize_t{10'000'000};   // frames per predict_batch / fit call

// A uint8 or float32 array of any other pixel dtype converted; other dtypes refused.
py::array pixel_array(py::handle obj, const char* what) {
  py::array a = py::array::ensure(obj);
  if (!a) throw OptionError(what, "expected a numpy array");
  if (a.dtype().is(py::dtype::of<std::uint8_t>()) || a.dtype().is(py::dtype::of<float>())) return a;
  const auto kind = a.dtype().kind();
  if (!(kind == 'f' || kind == 'u' || kind == 'i' || kind == 'b'))
    throw OptionError(what, std::string("dtype '") + py::str(a.dtype()).cast<std::string>() + "' is not a pixel type (use uint8 or float32)");
  py::array f = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(a);  // a converted copy
  if (!f) throw OptionError(what, "cannot be converted to float32 (too large for memory?)");
  return f;
}

std::string shape_text(const py::array& a) {
  return py::str(py::cast(std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim()))).cast<std::string>();
}

// The view of the image whose height axis is `axis` (then width, then channels if present) at `data`.
ImageView view_at(const py::array& a, int axis, const void* data, const char* what) {
  const bool colour = a.ndim() == axis + 3;
  const py::ssize_t h = a.shape(axis), w = a.shape(axis + 1), c = colour ? a.shape(axis + 2) : 1;
  if (h < 1 || w < 1 || h > kMaxSide || w > kMaxSide)
    throw OptionError(what, "shape " + shape_text(a) + ": an image needs 1.." + std::to_string(kMaxSide) + " rows and columns");
  if (c != 1 && c != 3) throw OptionError(what, "has " + std::to_string(c) + " channels (use 1 or 3)");
  const bool f32 = a.dtype().is(py::dtype::of<float>());
  ImageView v = f32 ? ImageView::contiguous(static_cast<const float*>(data), static_cast<int>(w), static_cast<int>(h), static_cast<int>(c))
                    : ImageView::contiguous(static_cast<const std::uint8_t*>(data), static_cast<int>(w), static_cast<int>(h), static_cast<int>(c));
  v.row_stride = a.strides(axis);
  v.pixel_stride = a.strides(axis + 1);
  return v;
}

// The channels of a pixel must sit together: else a C-ordered copy.
py::array channels_together(py::array a, const char* what) {
  if (a.strides(a.ndim() - 1) == static_cast<py::ssize_t>(a.itemsize())) return a;
  py::array c = py::array::ensure(a, py::array::c_style);
  if (!c) throw OptionError(what, "shape " + shape_text(a) + ": cannot be copied to contiguous memory (too large?)");
  return c;
}

PyImage image_from(py::handle obj, const char* what = "image") {
  py::array a = pixel_array(obj, what);
  if (a.ndim() != 2 && a.ndim() != 3) throw OptionError(what, "shape " + shape_text(a) + " is not (H, W) or (H, W, C)");
  if (a.ndim() == 3) {
    if (a.shape(2) != 1 && a.shape(2) != 3) throw OptionError(what, "has " + std::to_string(a.shape(2)) + " channels (use 1 or 3)");
    a = channels_together(a, what);
  }
  const ImageView v = view_at(a, 0, a.data(), what);
  return PyImage{a, v};
}

// Frames (N, H, W[, C]) read in place: frame i is the view at data + i · stride(0), no per-frame object.
struct PyStack {
  py::array array;
  py::ssize_t frames = 0;
  ImageView frame(py::ssize_t i) const {
    ImageView v = first;
    v.data = static_cast<const std::uint8_t*>(array.data()) + i * array.strides(0);
    return v;
  }
  ImageView first;
};

PyStack stack_from(py::handle obj, const char* what = "images") {
  py::array a = pixel_array(obj, what);
  if (a.ndim() != 3 && a.ndim() != 4) throw OptionError(what, "shape " + shape_text(a) + " is not (N, H, W) or (N, H, W, C)");
  if (a.shape(0) > kMaxBatch)
    throw OptionError(what, std::to_string(a.shape(0)) + " frames in one call; at most " + std::to_string(kMaxBatch) + " (split the batch)");
  if (a.ndim() == 4) {
    if (a.shape(3) != 1 && a.shape(3) != 3) throw OptionError(what, "has " + std::to_string(a.shape(3)) + " channels (use 1 or 3)");
    a = channels_together(a, what);
  }
  PyStack st{a, a.shape(0), {}};
  st.first = view_at(a, 1, a.data(), what);
  return st;
}

py::array to_numpy(const Image8& img) {
  std::vector<py::ssize_t> shape = {img.height, img.width};
  if (img.channels == 3) shape.push_back(3);
  py::array_t<std::uint8_t> a(shape);
  std::copy(img.pixels.begin(), img.pixels.end(), a.mutable_data());
  return a;
}

// ---- the result of one prediction
struct PyPrediction {
  std::string status, reason;
  Eigen::VectorXd action, components;
  double residual = 0, distance = 0;
  std::string refused_by;
  std::vector<int> outside;
  std::vector<std::string> outputs;
};

PyPrediction result(const SkillModel& m, const Prediction& p) {
  PyPrediction r;
  r.status = to_string(p.status);
  if (p.status == PredictStatus::bad_input) r.reason = to_string(p.pattern);
  r.action = p.action;
  r.components = p.components;
  r.residual = p.residual;
  r.distance = p.distance;
  if (p.status == PredictStatus::unfamiliar_pattern) r.refused_by = to_string(p.refused_by);
  for (int b = 0; b < 32; ++b)
    if (p.outside_mask >> b & 1u) r.outside.push_back(b);
  r.outputs = m.output_columns();
  return r;
}

// The images of one frame: a single array, a list of arrays, or a Frame from the simulated cell.
std::vector<PyImage> frame_images(py::handle images) {
  std::vector<PyImage> out;
  if (images.is_none()) return out;
  if (py::isinstance<py::list>(images) || py::isinstance<py::tuple>(images)) {
    for (auto item : images) out.push_back(image_from(item));
  } else {
    out.push_back(image_from(images));
  }
  return out;
}

PyPrediction predict(const SkillModel& m, py::handle images, const std::optional<std::vector<double>>& values) {
  std::vector<PyImage> imgs = frame_images(images);
  if (imgs.size() > static_cast<std::size_t>(kMaxFrameImages)) throw OptionError("images", "too many images for one frame");
  std::array<ImageView, kMaxFrameImages> views;
  for (std::size_t i = 0; i < imgs.size(); ++i) views[i] = imgs[i].view;
  Prediction p = m.make_prediction();
  const std::vector<double> v = values.value_or(std::vector<double>());
  m.predict(FrameView{std::span<const ImageView>(views.data(), imgs.size()), v}, p);
  return result(m, p);
}

// Many frames at once: images (N, H, W[, C]) — or a list of such arrays for multi-image
// models — and values (N, r); the loop runs without the GIL.
py::dict predict_batch(const SkillModel& m, py::handle images, const std::optional<Eigen::MatrixXd>& values) {
  std::vector<PyStack> stacks;
  if (!images.is_none()) {
    if (py::isinstance<py::list>(images) || py::isinstance<py::tuple>(images))
      for (auto a : images) stacks.push_back(stack_from(a));
    else
      stacks.push_back(stack_from(images));
  }
  if (stacks.size() > static_cast<std::size_t>(kMaxFrameImages)) throw OptionError("images", "too many images for one frame");
  if (values && values->rows() > kMaxBatch) throw OptionError("values", "at most " + std::to_string(kMaxBatch) + " rows in one call (split the batch)");
  py::ssize_t n = values ? values->rows() : 0;
  for (const auto& s : stacks) {
    if (n && s.frames != n) throw OptionError("images", "as many frames as rows of values are needed");
    n = s.frames;
  }
  const auto q = static_cast<Eigen::Index>(m.output_columns().size());
  const Eigen::Index k = m.controller().inputs();
  Eigen::MatrixXd action(n, q), components(n, k);
  Eigen::VectorXd residual(n), distance(n);
  std::vector<std::string> status(static_cast<std::size_t>(n));
  {
    py::gil_scoped_release free;
    Prediction p = m.make_prediction();
    std::array<ImageView, kMaxFrameImages> views;
    std::vector<double> v;
    for (py::ssize_t i = 0; i < n; ++i) {
      for (std::size_t s = 0; s < stacks.size(); ++s) views[s] = stacks[s].frame(i);
      if (values) {
        v.resize(static_cast<std::size_t>(values->cols()));
        for (Eigen::Index j = 0; j < values->cols(); ++j) v[static_cast<std::size_t>(j)] = (*values)(i, j);
      }
      m.predict(FrameView{std::span<const ImageView>(views.data(), stacks.size()), v}, p);
      action.row(i) = p.action.transpose();
      components.row(i) = p.components.transpose();
      residual[i] = p.residual;
      distance[i] = p.distance;
      status[static_cast<std::size_t>(i)] = to_string(p.status);
    }
  }
  py::dict d;
  d["status"] = status;
  d["action"] = action;
  d["components"] = components;
  d["residual"] = residual;
  d["distance"] = distance;
  d["outputs"] = m.output_columns();
  return d;
}

// ---- SkillModel.fit from a folder or from numpy arrays
SkillModel fit(py::object data, py::object images, py::object outputs, py::object inputs, py::object output_names,
               py::object input_names, py::object units, py::kwargs options) {
  SkillOptions o;
  // a dataset folder of check frames (SkillModel::fit with check); unset: the data's check/ folder
  // if it has one, as train does; "" or False: k-fold validation
  std::optional<std::string> check;
  for (auto [k, v] : options) {
    const std::string name = k.cast<std::string>();
    if (name == "check") {
      if (py::isinstance<py::bool_>(v) && !v.cast<bool>()) check = "";
      else if (!v.is_none()) check = py::str(v).cast<std::string>();
      continue;
    }
    std::string text;
    if (py::isinstance<py::bool_>(v))
      text = v.cast<bool>() ? "true" : "false";
    else if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v)) {
      for (auto x : v) text += (text.empty() ? "" : ",") + py::str(x).cast<std::string>();
    } else if (v.is_none()) {
      continue;
    } else {
      text = py::str(v).cast<std::string>();
    }
    set_skill_option(o, name, text);
  }
  auto names_of = [](py::object names, py::ssize_t count, const char* stem) {
    std::vector<std::string> out;
    if (!names.is_none()) return names.cast<std::vector<std::string>>();
    for (py::ssize_t i = 0; i < count; ++i) out.push_back(stem + std::to_string(i + 1));
    return out;
  };
  if (!data.is_none()) {  // a dataset folder; inputs / outputs then name its columns
    if (!images.is_none()) throw OptionError("data", "give a dataset folder or arrays, not both");
    if (!inputs.is_none()) o.inputs = inputs.cast<std::vector<std::string>>();
    if (!outputs.is_none()) o.outputs = outputs.cast<std::vector<std::string>>();
    const Dataset d = Dataset::open(py::str(data).cast<std::string>());
    if (!check) check = d.check_folder();
    if (!check->empty() && *check != "none") {
      const Dataset c = Dataset::open(*check);
      py::gil_scoped_release free;
      return SkillModel::fit(d, c, o);
    }
    py::gil_scoped_release free;
    return SkillModel::fit(d, o);
  }
  if (check && !check->empty()) throw OptionError("check", "a check dataset goes with data= (a dataset folder), not with arrays");
  if (outputs.is_none()) throw OptionError("outputs", "give the motion values: an (N, q) array or a dict name → (N,) array");
  // outputs: (N, q) array or {name: (N,)}
  Eigen::MatrixXd Y;
  std::vector<std::string> out_names;
  if (py::isinstance<py::dict>(outputs)) {
    for (auto [k, v] : outputs.cast<py::dict>()) {
      const Eigen::VectorXd col = v.cast<Eigen::VectorXd>();
      if (Y.size() == 0) Y.resize(col.size(), 0);
      if (col.size() != Y.rows()) throw OptionError("outputs", "every output needs one value per frame");
      Y.conservativeResize(Y.rows(), Y.cols() + 1);
      Y.col(Y.cols() - 1) = col;
      out_names.push_back(k.cast<std::string>());
    }
  } else {
    py::array a = py::array_t<double, py::array::forcecast>::ensure(outputs);
    if (!a) throw OptionError("outputs", "expected a numeric array");
    Y = a.ndim() == 1 ? Eigen::MatrixXd(a.cast<Eigen::VectorXd>()) : a.cast<Eigen::MatrixXd>();
    out_names = names_of(output_names, Y.cols(), "y");
  }
  if (static_cast<Eigen::Index>(out_names.size()) != Y.cols()) throw OptionError("output_names", "one name per output column");
  Eigen::MatrixXd X;
  std::vector<std::string> in_names;
  if (!inputs.is_none()) {
    py::array a = py::array_t<double, py::array::forcecast>::ensure(inputs);
    if (!a) throw OptionError("inputs", "expected a numeric array");
    X = a.ndim() == 1 ? Eigen::MatrixXd(a.cast<Eigen::VectorXd>()) : a.cast<Eigen::MatrixXd>();
    if (X.rows() != Y.rows()) throw OptionError("inputs", "as many rows as outputs are needed");
    in_names = names_of(input_names, X.cols(), "x");
  }
  std::vector<PyStack> stacks;
  if (!images.is_none()) {
    if (py::isinstance<py::list>(images) || py::isinstance<py::tuple>(images))
      for (auto s : images) stacks.push_back(stack_from(s));
    else
      stacks.push_back(stack_from(images));
  }
  std::vector<std::vector<ImageView>> frames;
  for (const auto& s : stacks)
    if (s.frames != Y.rows()) throw OptionError("images", "one image per row of outputs is needed");
  if (!stacks.empty()) {
    frames.resize(static_cast<std::size_t>(Y.rows()));
    for (std::size_t i = 0; i < frames.size(); ++i)
      for (const auto& s : stacks) frames[i].push_back(s.frame(static_cast<py::ssize_t>(i)));
  }
  std::vector<std::string> image_columns;
  for (std::size_t i = 0; i < stacks.size(); ++i) image_columns.push_back(i == 0 ? "image" : "image" + std::to_string(i + 1));
  Eigen::MatrixXd values(Y.rows(), X.cols() + Y.cols());
  values << X, Y;
  std::vector<std::string> columns = in_names;
  columns.insert(columns.end(), out_names.begin(), out_names.end());
  std::map<std::string, std::string> unit_map;
  if (!units.is_none()) {
    const auto u = units.cast<std::vector<std::string>>();
    if (u.size() != out_names.size()) throw OptionError("units", "one unit per output");
    for (std::size_t i = 0; i < u.size(); ++i) unit_map[out_names[i]] = u[i];
  }
  if (o.inputs.empty()) o.inputs = in_names;
  if (o.outputs.empty()) o.outputs = out_names;
  const Dataset d = Dataset::in_memory(image_columns, std::move(frames), columns, values, out_names, unit_map);
  py::gil_scoped_release free;
  return SkillModel::fit(d, o);
}

// A library JSON object as a dict (one renderer for every front end, docs/json.md); the listed
// per-output figures as numpy arrays, as a Python user computes with them.
py::dict json_dict(const std::string& text, std::initializer_list<const char*> arrays = {}) {
  py::dict d = py::module_::import("json").attr("loads")(text);
  py::object asarray = py::module_::import("numpy").attr("asarray");
  for (const char* k : arrays) d[k] = asarray(d[k], py::arg("dtype") = "float64");
  return d;
}

py::dict summary_dict(const SkillModel& m) {
  return json_dict(to_json(m.fit_summary()), {"training_rms", "validation_rms", "smoothness"});
}

#if EIGENSKILL_WITH_SIM
// The simulated cell behind a Python Cell, checked to exist: Cell.__new__(Cell) without __init__
// makes an instance whose C++ object was never built.
sim::ScenarioCell& cell_of(py::handle self) {
  if (!py::isinstance<sim::ScenarioCell>(self)) throw OptionError("cell", "not an eigenskill.Cell");
  auto* inst = reinterpret_cast<py::detail::instance*>(self.ptr());
  if (!inst->get_value_and_holder().holder_constructed())
    throw Error("this Cell was never made: use eigenskill.Cell(scenario, ...)");
  return self.cast<sim::ScenarioCell&>();
}
#endif

// A robot program behind a Python RobotProgram, checked to exist as Cell is (cell_of).
RobotProgram& program_of(py::handle self) {
  if (!py::isinstance<RobotProgram>(self)) throw OptionError("robot", "not an eigenskill.RobotProgram");
  auto* inst = reinterpret_cast<py::detail::instance*>(self.ptr());
  if (!inst->get_value_and_holder().holder_constructed())
    throw Error("this RobotProgram was never started: use eigenskill.RobotProgram(command, ...)");
  return self.cast<RobotProgram&>();
}

// ---- a robot written in Python: any object with sense() and move(correction)
class PyCell final : public Cell, public GroundTruth {
 public:
  explicit PyCell(py::object o) : o_(std::move(o)) {}
  Frame sense() override {
    py::object f = o_.attr("sense")();
    Frame frame;
    py::object images = py::hasattr(f, "images") ? f.attr("images") : f;
    for (const PyImage& img : frame_images(images)) {
      auto out = to_image8(img.view);  // the library's one 8-bit conversion
      if (!out) {  // NaN or Inf pixels: the frame is bad_input, as model.predict says (review 2: it was moved on)
        frame.images.clear();
        frame.status = PatternStatus::not_finite;
        break;
      }
      frame.images.push_back(std::move(*out));
    }
    if (py::hasattr(f, "values")) frame.values = f.attr("values").cast<std::vector<double>>();
    return frame;
  }
  void move(const Eigen::VectorXd& c) override { o_.attr("move")(c); }
  std::optional<bool> confirm() override {
    if (!py::hasattr(o_, "confirm")) return std::nullopt;
    py::object r = o_.attr("confirm")();
    return r.is_none() ? std::nullopt : std::optional<bool>(r.cast<bool>());
  }
  Eigen::VectorXd pose_error() const override { return o_.attr("pose_error")().cast<Eigen::VectorXd>(); }
  bool has_truth() const { return py::hasattr(o_, "pose_error"); }

 private:
  py::object o_;
};

py::dict servo_dict(const ServoSummary& s) {
  py::dict d;
  d["reason"] = to_string(s.reason);
  d["converged"] = s.converged();
  d["steps"] = s.steps;
  d["true_error"] = s.true_error.size() ? py::cast(s.true_error) : py::none();
  py::list trace;
  for (const auto& t : s.trace) {
    py::dict step;
    step["status"] = to_string(t.status);
    step["action"] = t.action;
    step["components"] = t.components;
    step["residual"] = t.residual;
    step["moved"] = t.moved;
    step["confirmed"] = t.confirmed ? py::cast(*t.confirmed) : py::none();
    step["true_error"] = t.true_error.size() ? py::cast(t.true_error) : py::none();
    if (!t.frame.images.empty()) step["image"] = to_numpy(t.frame.images[0]);
    trace.append(step);
  }
  d["trace"] = trace;
  return d;
}
}  // namespace

PYBIND11_MODULE(_eigenskill, mod) {
  mod.doc() = "eigenskill: learn a sensor-based manipulation skill without hand-eye calibration — PCA of raw "
              "sensor patterns and an adaptive B-spline fuzzy controller.";
  auto error = py::register_exception<Error>(mod, "Error", PyExc_RuntimeError);
  py::register_exception<OptionError>(mod, "OptionError", error.ptr());
  py::register_exception<ImageError>(mod, "ImageError", error.ptr());
  py::register_exception<DatasetError>(mod, "DatasetError", error.ptr());
  py::register_exception<ModelFileError>(mod, "ModelFileError", error.ptr());
  py::register_exception<NumericalError>(mod, "NumericalError", error.ptr());
  py::register_exception<SimError>(mod, "SimError", error.ptr());

  // X.__new__(X) would make an instance with no C++ object behind it, and pybind11 hands its
  // methods uninitialised memory (review 2: SIGSEGVs): the classes made only by the library refuse
  // __new__; Cell, made by its constructor, checks that it was (cell_of).
  py::class_<PyPrediction>(mod, "Prediction", "The motion correction for one frame, with diagnostics.")
      .def_static("__new__", [](const py::args&, const py::kwargs&) -> py::object { throw py::type_error("a Prediction is made by SkillModel.predict"); })
      .def_readonly("status", &PyPrediction::status,
                    "ok, outside_trained_region (clamped), unfamiliar_pattern (do not move) or bad_input")
      .def_readonly("reason", &PyPrediction::reason, "why, when the status is bad_input")
      .def_readonly("action", &PyPrediction::action, "the correction per output, in the model's order")
      .def_readonly("components", &PyPrediction::components, "the principal components p_1 … p_n")
      .def_readonly("residual", &PyPrediction::residual, "the distance from the novelty eigenspace (N eigenvectors)")
      .def_readonly("distance", &PyPrediction::distance, "the distance to the nearest training projection in it")
      .def_readonly("refused_by", &PyPrediction::refused_by, "residual or distance: the novelty test that refused the frame")
      .def_readonly("outside", &PyPrediction::outside, "components outside the trained region")
      .def_property_readonly(
          "action_dict",
          [](const PyPrediction& p) {
            py::dict d;
            for (std::size_t i = 0; i < p.outputs.size(); ++i) d[py::str(p.outputs[i])] = p.action[static_cast<Eigen::Index>(i)];
            return d;
          },
          "the correction by output name")
      .def_property_readonly("ok", [](const PyPrediction& p) { return p.status == "ok"; })
      .def("__repr__", [](const PyPrediction& p) {
        std::ostringstream s;
        s << "Prediction(status=" << p.status << ", action=[" << p.action.transpose() << "], residual=" << p.residual << ")";
        return s.str();
      });

  py::class_<Eigenspace>(mod, "Eigenspace", "The eigenspace of the normed, mean-free patterns (§2.2).")
      .def_static("__new__", [](const py::args&, const py::kwargs&) -> py::object { throw py::type_error("an Eigenspace comes from SkillModel.eigenspace"); })
      .def_property_readonly("mean", [](const Eigenspace& e) { return Eigen::VectorXf(e.mean()); })
      .def_property_readonly("eigenvectors", [](const Eigenspace& e) { return Eigen::MatrixXf(e.eigenvectors()); },
                             "m × n, columns a_i, orthonormal")
      .def_property_readonly("eigenvalues", [](const Eigenspace& e) { return Eigen::VectorXf(e.eigenvalues()); })
      .def_property_readonly("spectrum", &Eigenspace::spectrum, "every eigenvalue the solver found")
      .def_property_readonly("explained_variance_ratio", &Eigenspace::explained_variance_ratio)
      .def_property_readonly("total_variance", &Eigenspace::total_variance)
      .def_property_readonly("solver", &Eigenspace::solver)
      .def_property_readonly("components", &Eigenspace::components)
      .def_property_readonly("dim", &Eigenspace::dim)
      .def(
          "project", [](const Eigenspace& e, const Eigen::VectorXf& x) { return e.project(x); }, py::arg("pattern"),
          "p = Aᵀ (x − m) of a preprocessed pattern")
      .def(
          "reconstruct", [](const Eigenspace& e, const Eigen::VectorXf& p) { return e.reconstruct(p); }, py::arg("components"))
      .def(
          "residual", [](const Eigenspace& e, const Eigen::VectorXf& x) { return e.residual(x); }, py::arg("pattern"));

  py::class_<BsplineController>(mod, "BsplineController", "The B-spline fuzzy controller (§2.3, §4.3).")
      .def_static("__new__", [](const py::args&, const py::kwargs&) -> py::object { throw py::type_error("a BsplineController comes from SkillModel.controller"); })
      .def_property_readonly("knots",
                             [](const BsplineController& c) {
                               std::vector<std::vector<double>> k;
                               for (const auto& kv : c.knots()) k.push_back(kv.knots());
                               return k;
                             })
      .def_property_readonly("orders",
                             [](const BsplineController& c) {
                               std::vector<int> o;
                               for (const auto& kv : c.knots()) o.push_back(kv.order());
                               return o;
                             })
      .def_property_readonly("grid",
                             [](const BsplineController& c) {
                               std::vector<int> g;
                               for (const auto& kv : c.knots()) g.push_back(kv.count());
                               return g;
                             })
      .def_property_readonly("control_vertices", [](const BsplineController& c) { return c.control_vertices(); },
                             "rules × outputs; rule r has term indices with r = Σ i_j · stride_j, input 0 slowest")
      .def_property_readonly("rules", &BsplineController::rules)
      .def("term_indices", &BsplineController::term_indices, py::arg("rule"))
      .def(
          "evaluate", [](const BsplineController& c, const Eigen::VectorXd& p) { return c.evaluate(p); }, py::arg("components"))
      .def(
          "rules_text",
          [](const BsplineController& c, const std::vector<std::string>& in, const std::vector<std::string>& out, long max_rules) {
            return c.rules_text(in, out, max_rules);
          },
          py::arg("input_names") = std::vector<std::string>(), py::arg("output_names") = std::vector<std::string>(),
          py::arg("max_rules") = 50, "the rules in the paper's form: IF p1 IS X1_i AND … THEN dx IS …");

  py::class_<SkillModel>(mod, "SkillModel", "The skill: preprocess → eigenspace → B-spline controller (§3, Fig. 4).")
      .def_static("__new__", [](const py::args&, const py::kwargs&) -> py::object {
        throw py::type_error("a SkillModel is made by SkillModel.load(path) or SkillModel.fit(...)");
      })
      .def_static("load", &SkillModel::load, py::arg("path"), "read a model file")
      .def_static("fit", &fit, py::arg("data") = py::none(), py::kw_only(), py::arg("images") = py::none(),
                  py::arg("outputs") = py::none(), py::arg("inputs") = py::none(), py::arg("output_names") = py::none(),
                  py::arg("input_names") = py::none(), py::arg("units") = py::none(),
                  "train from a dataset folder (data=) or from numpy arrays: images (N, H, W[, C]) uint8/float, "
                  "outputs (N, q) or {name: (N,)}, inputs (N, r); the options are the train command's (components=5, "
                  "basis=[11, 7, 7], smoothness='auto', …; eigenskill.option_table() lists them)")
      .def(
          "save", [](const SkillModel& m, const std::string& path) { m.save(path); }, py::arg("path"),
          "write the model file: to a new name or over a model file (never over other files)")
      .def("predict", &predict, py::arg("images") = py::none(), py::arg("values") = py::none(),
           "the correction for one frame: an (H, W[, C]) array (a list for multi-image models) read in place")
      .def("predict_batch", &predict_batch, py::arg("images") = py::none(), py::arg("values") = py::none(),
           "many frames: images (N, H, W[, C]); returns a dict of arrays (status, action, components, residual, distance)")
      .def(
          "evaluate",
          [](const SkillModel& m, const std::string& data) {
                      const Dataset d = Dataset::open(data);
            EvaluationSummary r;
            {
              py::gil_scoped_release free;
              r = m.evaluate(d);
            }
            py::dict out;
            for (std::size_t i = 0; i < r.outputs.size(); ++i)
              out[py::str(r.outputs[i])] =
                  py::dict(py::arg("rms") = r.rms[static_cast<Eigen::Index>(i)], py::arg("max") = r.max_error[static_cast<Eigen::Index>(i)]);
            return py::dict(py::arg("frames") = r.frames, py::arg("outputs") = out,
                            py::arg("unfamiliar_fraction") = r.unfamiliar_fraction(),
                            py::arg("outside_fraction") = r.frames ? static_cast<double>(r.outside) / r.frames : 0.0,
                            py::arg("bad_frames") = r.bad);
          },
          py::arg("data"), "held-out RMS and max error per output on a dataset folder")
      .def_property_readonly("outputs", [](const SkillModel& m) { return m.output_columns(); })
      .def_property_readonly("units", [](const SkillModel& m) { return m.output_units(); })
      .def_property_readonly("inputs", [](const SkillModel& m) { return m.input_columns(); })
      .def_property_readonly("image_columns", [](const SkillModel& m) { return m.image_columns(); })
      .def_property_readonly("controller_kind", [](const SkillModel& m) { return to_string(m.controller().kind()); })
      .def_property_readonly("components", [](const SkillModel& m) { return m.components(); },
                             "n: the eigenvectors the controller uses (the eigenspace may hold more, for novelty)")
      .def_property_readonly(
          "novelty",
          [](const SkillModel& m) {
            py::dict d = json_dict(to_json(m.novelty()));
            d["held_out"] = m.novelty().held_out;  // the calibration distances, k × 2
            return d;
          },
          "the calibrated novelty tests: thresholds, the expected false-refusal rate, the held-out calibration distances")
      .def_property_readonly("eigenspace", [](const SkillModel& m) -> py::object {
        return m.has_eigenspace() ? py::cast(m.eigenspace(), py::return_value_policy::copy) : py::none();
      })
      .def_property_readonly("controller", [](const SkillModel& m) -> py::object {
        return m.bspline() ? py::cast(*m.bspline(), py::return_value_policy::copy) : py::none();
      })
      .def_property_readonly("training_projections", [](const SkillModel& m) { return m.training_projections(); })
      .def_property_readonly("training_outputs", [](const SkillModel& m) { return m.training_outputs(); })
      .def_property_readonly("fit_summary", &summary_dict)
      .def_property_readonly("report", [](const SkillModel& m) { return m.training_report(); });

  mod.def(
      "option_table",
      [] {
        py::list out;
        for (const auto& o : skill_option_table())
          out.append(py::dict(py::arg("name") = o.name, py::arg("kind") = o.kind, py::arg("default") = o.default_value,
                              py::arg("help") = o.help));
        return out;
      },
      "the options SkillModel.fit takes: name, kind, default, help");

  mod.def(
      "set_online_threads",
      [](int threads, double spin_us) {
        if (!(spin_us >= 0 && spin_us <= 1e9))
          throw OptionError("spin_us", std::to_string(spin_us) + "; 0 to 1e9 microseconds");
        set_online_threads(threads, std::chrono::microseconds(static_cast<long long>(std::ceil(spin_us))));
      },
      py::arg("threads"), py::kw_only(), py::arg("spin_us") = 1000.0,
      "1 or 2 threads for each projection of predict (2: the pass over the eigenvectors split with a helper "
      "thread that spins spin_us after each call, then sleeps); the results are bit-identical either way");
  mod.def("online_threads", &online_threads, "the threads each projection uses: 1 or 2");

  // ---- the simulated cell
  py::class_<Frame>(mod, "Frame", "One sensor pattern: the images and the sensor values of a time step.")
      .def_static("__new__", [](const py::args&, const py::kwargs&) -> py::object { throw py::type_error("a Frame comes from Cell.sense"); })
      .def_property_readonly("images",
                             [](const Frame& f) {
                               py::list l;
                               for (const auto& img : f.images) l.append(to_numpy(img));
                               return l;
                             })
      .def_property_readonly("values", [](const Frame& f) { return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(f.values.data(), static_cast<Eigen::Index>(f.values.size()))); })
      .def_property_readonly("image", [](const Frame& f) -> py::object {
        if (f.images.empty()) return py::none();
        return to_numpy(f.images[0]);
      });

#if EIGENSKILL_WITH_SIM
  py::class_<sim::ScenarioCell>(mod, "Cell", "The simulated robot cell (MuJoCo, offscreen): scenario 'grasp' (§4) or 'hole' (§5).")
      .def(py::init([](const std::string& scenario, const std::string& scene, const std::string& camera, const std::string& body,
                       double noise, double light_jitter, double actuation_noise, double screw_turn, bool rgb, std::uint64_t seed,
                       const std::vector<std::string>& dof, const std::vector<double>& range) {
             sim::CellOptions o;
             o.scene = scene, o.camera = camera, o.body = body, o.camera_noise = noise, o.light_jitter = light_jitter;
             o.actuation_noise = actuation_noise, o.screw_turn = screw_turn, o.gray = !rgb, o.seed = seed;
             o.dof = dof, o.range = range;
             return std::make_unique<sim::ScenarioCell>(sim::scenario_from_string(scenario), o);
           }),
           py::arg("scenario") = "grasp", py::kw_only(), py::arg("scene") = "", py::arg("camera") = "", py::arg("body") = "",
           py::arg("noise") = 0.0, py::arg("light_jitter") = 0.0, py::arg("actuation_noise") = 0.0, py::arg("screw_turn") = 20.0,
           py::arg("rgb") = false, py::arg("seed") = 1, py::arg("dof") = std::vector<std::string>{},
           py::arg("range") = std::vector<double>{})
      .def("sense", [](py::handle self) { return cell_of(self).sense(); }, "one frame at the current pose (image + wrist F/T)")
      .def("move", [](py::handle self, const Eigen::VectorXd& c) { cell_of(self).move(c); }, py::arg("correction"),
           "a relative move in the scenario's units")
      .def("confirm", [](py::handle self) { return cell_of(self).confirm(); }, "hole: the force check of the insertion; grasp: None")
      .def("pose_error", [](py::handle self) { return cell_of(self).pose_error(); }, "the true displacement from the goal (simulation only)")
      .def("set_displacement", [](py::handle self, const Eigen::VectorXd& d) { cell_of(self).set_displacement(d); },
           py::arg("displacement"))
      .def_property_readonly("displacement", [](py::handle self) { return cell_of(self).displacement(); })
      .def("establish_contact", [](py::handle self) { return cell_of(self).establish_contact(); },
           "hole: raise the screw until the force rises (§5.4)")
      .def("screw_in_hole", [](py::handle self) { return cell_of(self).screw_in_hole(); })
      .def("wrist", [](py::handle self) { return cell_of(self).wrist(); }, "wrist force/torque fx fy fz [N], tx ty tz [N m]")
      .def_property_readonly("scenario", [](py::handle self) { return sim::to_string(cell_of(self).scenario()); })
      .def_property_readonly("spec",
                             [](py::handle self) {
                               const auto& s = cell_of(self).spec();
                               return py::dict(py::arg("outputs") = s.outputs, py::arg("units") = s.units,
                                               py::arg("range") = s.range, py::arg("tolerance") = s.tolerance,
                                               py::arg("grid") = s.grid);
                             })
      .def(
          "collect",
          [](py::handle self, const std::string& folder, std::vector<int> grid, int samples, double range_scale,
             bool with_ft, std::uint64_t seed, bool overwrite, const std::string& design, bool resume) {
            sim::ScenarioCell& c = cell_of(self);
            sim::CollectOptions o;
            o.grid = std::move(grid), o.samples = samples, o.range_scale = range_scale, o.with_ft = with_ft, o.seed = seed;
            o.overwrite = overwrite, o.resume = resume;
            o.kind = design_kind_from_string(design);
            return sim::collect(c, o, folder).frames;
          },
          py::arg("folder"), py::kw_only(), py::arg("grid") = std::vector<int>(), py::arg("samples") = 0,
          py::arg("range_scale") = 1.0, py::arg("with_ft") = true, py::arg("seed") = 1, py::arg("overwrite") = false,
          py::arg("design") = "auto", py::arg("resume") = false,
          "record a dataset by systematic perturbation around the goal (§4.2); returns the number of frames");
#endif
  mod.attr("has_sim") = bool(EIGENSKILL_WITH_SIM);  // False: built with -DEIGENSKILL_SIM=OFF, no eigenskill.Cell

  py::class_<RobotProgram>(mod, "RobotProgram",
                           "a robot behind the line protocol of docs/robot-adapter.md: the program is started through "
                           "/bin/sh -c, greeted, asked to sense and move; it runs in a process group of its own and is "
                           "stopped (SIGTERM, then SIGKILL) when this object goes or close() is called")
      .def(py::init([](const std::string& command, const SkillModel* model, std::vector<std::string> dof,
                       std::vector<std::string> units, double timeout) {
             if (model) return std::make_unique<RobotProgram>(command, *model, timeout);
             RobotGreeting g;
             g.mode = "collect";
             for (const auto& a : pose_axes(dof)) g.outputs.push_back(a.output), g.units.push_back(a.unit);
             if (!units.empty()) g.units = std::move(units);
             return std::make_unique<RobotProgram>(command, g, timeout);
           }),
           py::arg("command"), py::kw_only(), py::arg("model") = nullptr, py::arg("dof") = std::vector<std::string>(),
           py::arg("units") = std::vector<std::string>(), py::arg("timeout") = 30.0, py::keep_alive<1, 3>(),
           "model=: a servo session for that model (its frames checked against it); dof=: a collect session")
      .def("close", [](py::handle self) { program_of(self).close(); }, "quit the program and stop its process group")
      .def("start", [](py::handle self, int trial) { program_of(self).start(trial); }, py::arg("trial"),
           "servo: the robot sets up trial N ('start N' → 'ok')")
      .def("goal", [](py::handle self) { program_of(self).goal(); }, "the robot stands at the goal ('goal' → 'ok')")
      .def("sense", [](py::handle self) { return program_of(self).sense(); })
      .def("move", [](py::handle self, const Eigen::VectorXd& c) { program_of(self).move(c); }, py::arg("correction"))
      .def_property_readonly("version", [](py::handle self) { return program_of(self).version(); })
      .def_property_readonly("images", [](py::handle self) { return program_of(self).images(); })
      .def_property_readonly("inputs", [](py::handle self) { return program_of(self).inputs(); })
      .def_property_readonly("knows_truth", [](py::handle self) { return program_of(self).knows_truth(); });

  mod.def(
      "collect",
      [](py::object robot, const std::string& folder, const std::vector<std::string>& dof, const std::vector<double>& range,
         std::vector<int> grid, int samples, const std::string& design, std::uint64_t seed, std::vector<std::string> units,
         std::vector<std::string> inputs, int images, bool overwrite, bool resume) {
        CollectPlan plan;
        for (const auto& a : pose_axes(dof)) plan.outputs.push_back(a.output), plan.units.push_back(a.unit);
        if (!units.empty()) plan.units = std::move(units);
        plan.range = Eigen::Map<const Eigen::VectorXd>(range.data(), static_cast<Eigen::Index>(range.size()));
        plan.design.kind = design_kind_from_string(design);
        plan.design.grid = std::move(grid), plan.design.samples = samples, plan.design.seed = seed;
        plan.default_grid.assign(dof.size(), 7);
        plan.image_columns.clear();
        for (int i = 0; i < images; ++i) plan.image_columns.push_back(i ? "image" + std::to_string(i + 1) : "image");
        plan.inputs = std::move(inputs);
        plan.overwrite = overwrite, plan.resume = resume;
        PyCell py_robot(robot);
        Cell* cell = &py_robot;
        if (py::isinstance<RobotProgram>(robot)) {  // its hello said what each frame holds
          auto& program = program_of(robot);
          plan.image_columns.clear();
          for (std::size_t i = 0; i < program.images(); ++i)
            plan.image_columns.push_back(i ? "image" + std::to_string(i + 1) : "image");
          plan.inputs = program.inputs();
          for (std::size_t i = 0; i < program.input_units().size(); ++i)
            plan.input_units[plan.inputs[i]] = program.input_units()[i];
          program.goal();
          cell = &program;
        }
        const CollectReport r = collect(*cell, plan, folder);
        return py::dict(py::arg("frames") = r.frames, py::arg("taken") = r.taken, py::arg("resumed_from") = r.resumed_from,
                        py::arg("goal_change") = r.goal_change);
      },
      py::arg("robot"), py::arg("folder"), py::kw_only(), py::arg("dof"), py::arg("range"),
      py::arg("grid") = std::vector<int>(), py::arg("samples") = 0, py::arg("design") = "auto", py::arg("seed") = 1,
      py::arg("units") = std::vector<std::string>(), py::arg("inputs") = std::vector<std::string>(), py::arg("images") = 1,
      py::arg("overwrite") = false, py::arg("resume") = false,
      "§4.2 on your robot (any object with sense() and move(correction), standing at the goal): moves it through "
      "the design, records a frame and its label (the move back) at each pose, each synced before the next move; "
      "returns it to the goal. resume=True continues an interrupted collection. Returns frames, taken, resumed_from, "
      "goal_change (gray levels RMS between the goal frames before and after).");

  mod.def(
      "run_servo",
      [](const SkillModel& m, py::object cell, std::optional<Eigen::VectorXd> tolerance, int max_steps, double gain,
         double stop_fraction, bool confirm, bool keep_frames) {
              ServoOptions o;
        o.max_steps = max_steps, o.gain = gain, o.stop_fraction = stop_fraction, o.confirm = confirm, o.keep_frames = keep_frames;
#if EIGENSKILL_WITH_SIM
        if (py::isinstance<sim::ScenarioCell>(cell)) {
          auto& c = cell_of(cell);
          o.tolerance = tolerance.value_or(c.spec().tolerance);
          return servo_dict(run_servo(m, c, o, &c));
        }
#endif
        if (py::isinstance<RobotProgram>(cell)) {  // a program of the line protocol: its frames checked against m
          auto& r = program_of(cell);
          if (!tolerance) throw OptionError("tolerance", "give the tolerance per output for a robot");
          o.tolerance = *tolerance;
          return servo_dict(run_servo(m, r, o, r.knows_truth() ? &r : nullptr));
        }
        PyCell c(cell);
        if (!tolerance) throw OptionError("tolerance", "give the tolerance per output for a robot of your own");
        o.tolerance = *tolerance;
        return servo_dict(run_servo(m, c, o, c.has_truth() ? &c : nullptr));
      },
      py::arg("model"), py::arg("cell"), py::kw_only(), py::arg("tolerance") = py::none(), py::arg("max_steps") = 20,
      py::arg("gain") = 1.0, py::arg("stop_fraction") = 1.0, py::arg("confirm") = true, py::arg("keep_frames") = false,
      "the closed loop (§3.3): sense → predict → move until the predicted correction is inside the tolerance; "
      "cell is an eigenskill.Cell or any object with sense() and move(correction) (optionally confirm(), pose_error())");
  mod.attr("__version__") = EIGENSKILL_VERSION;
}
