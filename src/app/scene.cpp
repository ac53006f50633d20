#include "scene.hpp"

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include <simffd/error.hpp>

namespace simffd::app {

using nlohmann::json;

Scene builtin_scene(const std::string& name) {
    Scene s;
    s.name = name;
    if (name == "match") {
        s.model = Model::match;
        // Library defaults for the match (alpha, beta, thresholds); the relaxation gets
        // enough iterations to end within 1% of (1+τ) (DESIGN §6).
        s.deformer.relax.iterations = 32;
        s.camera.margin = 1.2f;
        s.camera.target_offset = {0.0f, 0.0f, 0.3f};
    } else if (name == "sheet") {
        s.model = Model::sheet;
        s.mesh.target_vertices = 20000;
        // A thin sheet: the flame below barely reaches the other face.
        s.burn.plume_drop = 0.01f;
        // Folds clamped and enough Jacobi iterations to end near (1+τ) with no inverted tets.
        s.deformer.sheet.max_fold = 0.15f;
        s.deformer.relax.iterations = 128;
        s.camera.azimuth_deg = -60.0f;
        s.camera.elevation_deg = 40.0f;
        s.camera.margin = 1.25f;
        s.camera.target_offset = {0.0f, 0.0f, 0.15f};
    } else {
        throw Error("unknown built-in scene '" + name + "' (expected match or sheet)");
    }
    return s;
}

namespace {

// ---- enums as strings -------------------------------------------------------------------
template <class E>
struct EnumNames;
template <>
struct EnumNames<Model> {
    static constexpr std::pair<Model, const char*> v[] = {{Model::match, "match"},
                                                          {Model::sheet, "sheet"}};
};
template <>
struct EnumNames<Anchor> {
    static constexpr std::pair<Anchor, const char*> v[] = {
        {Anchor::start, "start"}, {Anchor::end, "end"}, {Anchor::middle, "middle"}};
};
template <>
struct EnumNames<FoldWindow> {
    static constexpr std::pair<FoldWindow, const char*> v[] = {
        {FoldWindow::cosine, "cosine"}, {FoldWindow::gaussian, "gaussian"}};
};
template <>
struct EnumNames<FoldAxisPolicy> {
    static constexpr std::pair<FoldAxisPolicy, const char*> v[] = {
        {FoldAxisPolicy::alternate, "alternate"},
        {FoldAxisPolicy::x, "x"},
        {FoldAxisPolicy::y, "y"},
        {FoldAxisPolicy::random, "random"},
        {FoldAxisPolicy::angle, "angle"}};
};
template <>
struct EnumNames<FoldMode> {
    static constexpr std::pair<FoldMode, const char*> v[] = {{FoldMode::literal, "literal"},
                                                             {FoldMode::hinge, "hinge"}};
};
template <>
struct EnumNames<SheetMethod> {
    static constexpr std::pair<SheetMethod, const char*> v[] = {{SheetMethod::fold, "fold"},
                                                                {SheetMethod::springs, "springs"}};
};

template <class E>
std::string enum_name(E e) {
    for (auto& [value, name] : EnumNames<E>::v)
        if (value == e) return name;
    return "?";
}

json vec3_json(glm::vec3 v) { return json::array({v.x, v.y, v.z}); }

// ---- reading with key-path errors and unknown-key checks --------------------------------
class Reader {
public:
    Reader(const json& j, std::string path) : j_(j), path_(std::move(path)) {
        if (!j_.is_object()) fail(path_.empty() ? "the scene must be a JSON object"
                                                : path_ + " must be an object");
    }
    ~Reader() noexcept(false) {
        if (std::uncaught_exceptions() > 0) return;
        for (auto it = j_.begin(); it != j_.end(); ++it)
            if (!used_.count(it.key()))
                fail("unknown key " + key_path(it.key()));
    }

    bool has(const std::string& k) const { return j_.contains(k); }
    const json* find(const std::string& k) {
        auto it = j_.find(k);
        if (it == j_.end()) return nullptr;
        used_.insert(k);
        return &*it;
    }
    Reader object(const std::string& k) {
        used_.insert(k);
        return Reader(j_.at(k), key_path(k));
    }

    void get(const std::string& k, float& v) {
        if (auto* x = find(k)) {
            if (!x->is_number()) fail(key_path(k) + " must be a number");
            v = finite_float(*x, k);
        }
    }
    void get(const std::string& k, int& v) {
        if (auto* x = find(k)) {
            if (!x->is_number_integer()) fail(key_path(k) + " must be an integer");
            long long i = x->get<long long>();
            if (i < INT32_MIN || i > INT32_MAX) fail(key_path(k) + " is out of range");
            v = int(i);
        }
    }
    void get(const std::string& k, std::uint32_t& v) {
        if (auto* x = find(k)) {
            if (!x->is_number_integer() || x->get<long long>() < 0 ||
                x->get<long long>() > UINT32_MAX)
                fail(key_path(k) + " must be an integer in 0..4294967295");
            v = std::uint32_t(x->get<long long>());
        }
    }
    void get(const std::string& k, std::size_t& v) {
        if (auto* x = find(k)) {
            if (!x->is_number_integer() || x->get<long long>() < 0)
                fail(key_path(k) + " must be a non-negative integer");
            v = std::size_t(x->get<long long>());
        }
    }
    void get(const std::string& k, bool& v) {
        if (auto* x = find(k)) {
            if (!x->is_boolean()) fail(key_path(k) + " must be true or false");
            v = x->get<bool>();
        }
    }
    void get(const std::string& k, std::string& v) {
        if (auto* x = find(k)) {
            if (!x->is_string()) fail(key_path(k) + " must be a string");
            v = x->get<std::string>();
        }
    }
    void get(const std::string& k, glm::vec3& v) {
        if (auto* x = find(k)) {
            if (!x->is_array() || x->size() != 3) fail(key_path(k) + " must be [x, y, z]");
            for (int i = 0; i < 3; ++i) {
                if (!(*x)[i].is_number()) fail(key_path(k) + " must be [x, y, z] numbers");
                v[i] = finite_float((*x)[i], k);
            }
        }
    }
    void get(const std::string& k, glm::mat4& m) {
        if (auto* x = find(k)) {
            if (!x->is_array() || x->size() != 16)
                fail(key_path(k) + " must be 16 numbers (column-major)");
            for (int i = 0; i < 16; ++i) {
                if (!(*x)[i].is_number()) fail(key_path(k) + " must be 16 numbers");
                m[i / 4][i % 4] = finite_float((*x)[i], k);
            }
        }
    }
    template <class E>
    void get_enum(const std::string& k, E& e) {
        if (auto* x = find(k)) {
            std::string names;
            if (x->is_string())
                for (auto& [value, name] : EnumNames<E>::v) {
                    if (x->get<std::string>() == name) {
                        e = value;
                        return;
                    }
                }
            for (auto& [value, name] : EnumNames<E>::v)
                names += (names.empty() ? "" : " | ") + std::string(name);
            fail(key_path(k) + " must be one of: " + names);
        }
    }

    [[noreturn]] void fail(const std::string& what) const { throw Error("scene: " + what); }
    // JSON has no NaN/Inf, but 1e999 parses as Inf and 1e39 overflows a float: both are
    // errors naming the key, never a silent Inf.
    float finite_float(const json& x, const std::string& k) const {
        const double d = x.get<double>();
        const float f = float(d);
        if (!std::isfinite(d) || !std::isfinite(f))
            fail(key_path(k) + " must be finite (within ±3.4e38), got " + x.dump());
        return f;
    }
    std::string key_path(const std::string& k) const { return path_.empty() ? k : path_ + "." + k; }

private:
    const json& j_;
    std::string path_;
    std::set<std::string> used_;
};

}  // namespace

json scene_to_json(const Scene& s) {
    const DeformerSettings& d = s.deformer;
    const MatchParams& m = d.match;
    const SheetParams& sh = d.sheet;
    const burn::BurnParams& b = s.burn;
    const burn::Ignition& ig = s.ignition.ignition;
    json matrix = json::array();
    for (int i = 0; i < 16; ++i) matrix.push_back(d.object_to_world[i / 4][i % 4]);
    json j;
    j["name"] = s.name;
    j["model"] = enum_name(s.model);
    j["mesh"] = {{"file", s.mesh.file},
                 {"target_vertices", s.mesh.target_vertices},
                 {"normalize", s.mesh.normalize}};
    j["deformer"] = {
        {"padding", d.padding},
        {"explicit_frame", d.explicit_frame},
        {"frame",
         {{"origin", vec3_json(d.frame.origin)},
          {"x", vec3_json(d.frame.x)},
          {"y", vec3_json(d.frame.y)},
          {"z", vec3_json(d.frame.z)}}},
        {"object_to_world", matrix},
        {"threads", d.threads},
        {"match",
         {{"cells", m.cells},
          {"alpha", m.alpha},
          {"beta", m.beta},
          {"temperature_threshold", m.temperature_threshold},
          {"pyrolysis_threshold", m.pyrolysis_threshold},
          {"max_angle", m.max_angle},
          {"instantaneous", m.instantaneous},
          {"anchor", enum_name(m.anchor)}}},
        {"sheet",
         {{"cells_x", sh.cells_x},
          {"cells_y", sh.cells_y},
          {"alpha", sh.alpha},
          {"beta", sh.beta},
          {"temperature_threshold", sh.temperature_threshold},
          {"pyrolysis_threshold", sh.pyrolysis_threshold},
          {"max_fold", sh.max_fold},
          {"instantaneous", sh.instantaneous},
          {"lift", sh.lift},
          {"pull", sh.pull},
          {"falloff", sh.falloff},
          {"window", enum_name(sh.window)},
          {"axis_policy", enum_name(sh.axis_policy)},
          {"seed", sh.seed},
          {"method", enum_name(sh.method)},
          {"fold_mode", enum_name(sh.fold_mode)},
          {"reach", sh.reach},
          {"sink", sh.sink},
          {"contraction", sh.contraction},
          {"max_contraction", sh.max_contraction},
          {"spring_iterations", sh.spring_iterations}}},
        {"relax", {{"tau", d.relax.tau}, {"omega", d.relax.omega}, {"iterations", d.relax.iterations}}}};
    j["burn"] = {{"ambient_temperature", b.ambient_temperature},
                 {"initial_fuel", b.initial_fuel},
                 {"fuel_noise", b.fuel_noise},
                 {"diffusivity", b.diffusivity},
                 {"cooling_rate", b.cooling_rate},
                 {"ignition_temperature", b.ignition_temperature},
                 {"pre_exponential", b.pre_exponential},
                 {"activation_energy", b.activation_energy},
                 {"gas_constant", b.gas_constant},
                 {"char_fuel", b.char_fuel},
                 {"combustion_heat", b.combustion_heat},
                 {"flame_temperature", b.flame_temperature},
                 {"flame_heat_transfer", b.flame_heat_transfer},
                 {"plume_strength", b.plume_strength},
                 {"plume_reference_rate", b.plume_reference_rate},
                 {"plume_radius", b.plume_radius},
                 {"plume_spread", b.plume_spread},
                 {"plume_rise", b.plume_rise},
                 {"plume_drop", b.plume_drop},
                 {"emitter_cell", b.emitter_cell},
                 {"reaction_step", b.reaction_step},
                 {"stability", b.stability},
                 {"max_substeps", b.max_substeps},
                 {"threads", b.threads}};
    j["ignition"] = {{"auto", s.ignition.auto_point},
                     {"point", vec3_json(ig.point)},
                     {"radius", ig.radius},
                     {"temperature", ig.temperature},
                     {"duration", ig.duration},
                     {"heat_transfer", ig.heat_transfer}};
    j["camera"] = {{"azimuth_deg", s.camera.azimuth_deg},
                   {"elevation_deg", s.camera.elevation_deg},
                   {"fov_deg", s.camera.fov_deg},
                   {"margin", s.camera.margin},
                   {"target_offset", vec3_json(s.camera.target_offset)}};
    const RunSettings& r = s.run;
    j["run"] = {{"frames", r.frames},
                {"dt", r.dt},
                {"substeps", r.substeps},
                {"width", r.width},
                {"height", r.height},
                {"seed", r.seed},
                {"backend", r.backend},
                {"verify", r.verify},
                {"verify_tolerance", r.verify_tolerance},
                {"export_meshes", r.export_meshes},
                {"render", r.render},
                {"out", r.out},
                {"contact_columns", r.contact_columns},
                {"contact_frames", r.contact_frames}};
    return j;
}

Scene scene_from_json(const json& j) {
    Scene s;
    {
        Reader top(j, "");
        Model model = Model::match;
        top.get_enum("model", model);
        s = builtin_scene(model == Model::match ? "match" : "sheet");
        top.get("name", s.name);
        if (top.has("mesh")) {
            Reader r = top.object("mesh");
            r.get("file", s.mesh.file);
            r.get("target_vertices", s.mesh.target_vertices);
            r.get("normalize", s.mesh.normalize);
        }
        if (top.has("deformer")) {
            DeformerSettings& d = s.deformer;
            Reader r = top.object("deformer");
            r.get("padding", d.padding);
            r.get("explicit_frame", d.explicit_frame);
            if (r.has("frame")) {
                Reader f = r.object("frame");
                f.get("origin", d.frame.origin);
                f.get("x", d.frame.x);
                f.get("y", d.frame.y);
                f.get("z", d.frame.z);
            }
            r.get("object_to_world", d.object_to_world);
            r.get("threads", d.threads);
            if (r.has("match")) {
                MatchParams& m = d.match;
                Reader x = r.object("match");
                x.get("cells", m.cells);
                x.get("alpha", m.alpha);
                x.get("beta", m.beta);
                x.get("temperature_threshold", m.temperature_threshold);
                x.get("pyrolysis_threshold", m.pyrolysis_threshold);
                x.get("max_angle", m.max_angle);
                x.get("instantaneous", m.instantaneous);
                x.get_enum("anchor", m.anchor);
            }
            if (r.has("sheet")) {
                SheetParams& p = d.sheet;
                Reader x = r.object("sheet");
                x.get("cells_x", p.cells_x);
                x.get("cells_y", p.cells_y);
                x.get("alpha", p.alpha);
                x.get("beta", p.beta);
                x.get("temperature_threshold", p.temperature_threshold);
                x.get("pyrolysis_threshold", p.pyrolysis_threshold);
                x.get("max_fold", p.max_fold);
                x.get("instantaneous", p.instantaneous);
                x.get("lift", p.lift);
                x.get("pull", p.pull);
                x.get("falloff", p.falloff);
                x.get_enum("window", p.window);
                x.get_enum("axis_policy", p.axis_policy);
                x.get("seed", p.seed);
                x.get_enum("method", p.method);
                x.get_enum("fold_mode", p.fold_mode);
                x.get("reach", p.reach);
                x.get("sink", p.sink);
                x.get("contraction", p.contraction);
                x.get("max_contraction", p.max_contraction);
                x.get("spring_iterations", p.spring_iterations);
            }
            if (r.has("relax")) {
                Reader x = r.object("relax");
                x.get("tau", d.relax.tau);
                x.get("omega", d.relax.omega);
                x.get("iterations", d.relax.iterations);
            }
        }
        if (top.has("burn")) {
            burn::BurnParams& b = s.burn;
            Reader r = top.object("burn");
            r.get("ambient_temperature", b.ambient_temperature);
            r.get("initial_fuel", b.initial_fuel);
            r.get("fuel_noise", b.fuel_noise);
            r.get("diffusivity", b.diffusivity);
            r.get("cooling_rate", b.cooling_rate);
            r.get("ignition_temperature", b.ignition_temperature);
            r.get("pre_exponential", b.pre_exponential);
            r.get("activation_energy", b.activation_energy);
            r.get("gas_constant", b.gas_constant);
            r.get("char_fuel", b.char_fuel);
            r.get("combustion_heat", b.combustion_heat);
            r.get("flame_temperature", b.flame_temperature);
            r.get("flame_heat_transfer", b.flame_heat_transfer);
            r.get("plume_strength", b.plume_strength);
            r.get("plume_reference_rate", b.plume_reference_rate);
            r.get("plume_radius", b.plume_radius);
            r.get("plume_spread", b.plume_spread);
            r.get("plume_rise", b.plume_rise);
            r.get("plume_drop", b.plume_drop);
            r.get("emitter_cell", b.emitter_cell);
            r.get("reaction_step", b.reaction_step);
            r.get("stability", b.stability);
            r.get("max_substeps", b.max_substeps);
            r.get("threads", b.threads);
        }
        if (top.has("ignition")) {
            burn::Ignition& ig = s.ignition.ignition;
            Reader r = top.object("ignition");
            r.get("auto", s.ignition.auto_point);
            r.get("point", ig.point);
            r.get("radius", ig.radius);
            r.get("temperature", ig.temperature);
            r.get("duration", ig.duration);
            r.get("heat_transfer", ig.heat_transfer);
        }
        if (top.has("camera")) {
            Reader r = top.object("camera");
            r.get("azimuth_deg", s.camera.azimuth_deg);
            r.get("elevation_deg", s.camera.elevation_deg);
            r.get("fov_deg", s.camera.fov_deg);
            r.get("margin", s.camera.margin);
            r.get("target_offset", s.camera.target_offset);
        }
        if (top.has("run")) {
            RunSettings& x = s.run;
            Reader r = top.object("run");
            r.get("frames", x.frames);
            r.get("dt", x.dt);
            r.get("substeps", x.substeps);
            r.get("width", x.width);
            r.get("height", x.height);
            r.get("seed", x.seed);
            r.get("backend", x.backend);
            r.get("verify", x.verify);
            r.get("verify_tolerance", x.verify_tolerance);
            r.get("export_meshes", x.export_meshes);
            r.get("render", x.render);
            r.get("out", x.out);
            r.get("contact_columns", x.contact_columns);
            r.get("contact_frames", x.contact_frames);
        }
    }
    validate_scene(s);
    return s;
}

Scene load_scene_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error("cannot open scene file '" + path + "'");
    std::stringstream ss;
    ss << in.rdbuf();
    json j;
    try {
        j = json::parse(ss.str());
    } catch (const json::exception& e) {
        // parse_error, and out_of_range for a number beyond double (1e999: JSON has no Inf/NaN).
        throw Error("scene file '" + path + "' is not valid JSON: " + e.what());
    }
    try {
        return scene_from_json(j);
    } catch (const Error& e) {
        throw Error(path + ": " + e.what());
    }
}

void validate_scene(const Scene& s) {
    auto fail = [](const std::string& what) { throw Error("scene: " + what); };
    const RunSettings& r = s.run;
    if (r.frames < 1 || r.frames > 100000) fail("run.frames must be in 1..100000");
    if (!(r.dt > 0.0f) || !std::isfinite(r.dt) || r.dt > 60.0f) fail("run.dt must be in (0, 60] s");
    if (r.substeps < 1 || r.substeps > 1000) fail("run.substeps must be in 1..1000");
    if (r.width < 16 || r.width > 8192 || r.height < 16 || r.height > 8192)
        fail("run.width and run.height must be in 16..8192");
    if (r.backend != "vulkan" && r.backend != "cpu") fail("run.backend must be vulkan or cpu");
    if (!(r.verify_tolerance > 0.0f) || !std::isfinite(r.verify_tolerance))
        fail("run.verify_tolerance must be > 0");
    if (r.out.empty()) fail("run.out must not be empty");
    if (r.contact_columns < 1 || r.contact_columns > 64) fail("run.contact_columns must be in 1..64");
    if (r.contact_frames < 1 || r.contact_frames > 1024) fail("run.contact_frames must be in 1..1024");
    if (s.mesh.file.empty() && (s.mesh.target_vertices < 16 || s.mesh.target_vertices > 4000000))
        fail("mesh.target_vertices must be in 16..4000000");
    const CameraSettings& c = s.camera;
    for (float v : {c.azimuth_deg, c.elevation_deg, c.fov_deg, c.margin, c.target_offset.x,
                    c.target_offset.y, c.target_offset.z})
        if (!std::isfinite(v)) fail("camera values must be finite");
    if (c.fov_deg < 1.0f || c.fov_deg > 170.0f) fail("camera.fov_deg must be in 1..170");
    if (c.margin < 0.1f || c.margin > 100.0f) fail("camera.margin must be in 0.1..100");
    if (c.elevation_deg < -89.0f || c.elevation_deg > 89.0f)
        fail("camera.elevation_deg must be in -89..89");
    DeformerSettings d = s.deformer;
    d.model = s.model;
    validate_settings(d);
    burn::validate_burn_params(s.burn);
    burn::validate_ignition(s.ignition.ignition);
}

}  // namespace simffd::app
