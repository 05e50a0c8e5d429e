// The page of `illume serve`. It holds no model of its own: it builds its
// controls from the list the server sends (GET /api/scene), keeps their
// values, and asks the server for everything else: the image (a small
// preview while a slider moves, the full image when it stops), a pixel's
// explanation, the plots, and the saved scene.

const $ = (id) => document.getElementById(id);
const client = (crypto.randomUUID ? crypto.randomUUID() : String(Math.random()).slice(2)).replace(/[^A-Za-z0-9-]/g, "");

const state = {
  scene: null,      // GET /api/scene
  values: {},       // control id -> value
  generation: 0,    // of this page's render requests
  shown: -1,        // the generation of the image on screen
  previewBusy: false,
  previewAgain: false,
  pixel: null,      // [x, y] being explained
  sample: 0,
  imageUrl: null,
  plotUrls: {},
};

// 429: the server has as many requests waiting as it allows (other pages or
// scripts); this one is sent again after Retry-After, a few times.
async function post(path, body) {
  let response;
  for (let attempt = 0; ; attempt++) {
    response = await fetch(path, {
      method: "POST",
      headers: { "content-type": "application/json" },
      body: JSON.stringify(body),
    });
    if (response.status !== 429 || attempt === 3) break;
    const seconds = Number(response.headers.get("retry-after")) || 1;
    await new Promise((resolve) => setTimeout(resolve, Math.min(seconds, 5) * 1000));
  }
  if (!response.ok && response.status !== 204) {
    let message = `${response.status} ${response.statusText}`;
    try { message = (await response.json()).error || message; } catch { /* not JSON */ }
    throw new Error(message);
  }
  return response;
}

function showError(error) {
  const box = $("error");
  if (error) {
    box.textContent = String(error.message || error);
    box.hidden = false;
  } else {
    box.hidden = true;
  }
}

// ---- rendering -------------------------------------------------------------

async function render(preview) {
  const generation = ++state.generation;
  const t0 = performance.now();
  const image = $("image-select").value;
  try {
    const response = await post("/api/render", { client, generation, preview, image, values: state.values });
    if (response.status === 204 || generation < state.shown) return false; // superseded
    const blob = await response.blob();
    state.shown = generation;
    if (state.imageUrl) URL.revokeObjectURL(state.imageUrl);
    state.imageUrl = URL.createObjectURL(blob);
    const img = $("image");
    img.src = state.imageUrl;
    img.dataset.generation = String(generation);
    img.dataset.kind = preview ? "preview" : "full";
    const size = response.headers.get("x-image-size");
    const ms = response.headers.get("x-render-ms");
    const total = Math.round(performance.now() - t0);
    $("status").textContent = `${preview ? "preview" : "full image"} ${size} · render ${ms} ms · round trip ${total} ms`;
    showError(null);
    return true;
  } catch (error) {
    showError(error);
    return false;
  }
}

// While a slider moves: one preview at a time, the newest values next.
async function preview() {
  if (state.previewBusy) { state.previewAgain = true; return; }
  state.previewBusy = true;
  do {
    state.previewAgain = false;
    await render(true);
  } while (state.previewAgain);
  state.previewBusy = false;
}

// When a control settles: the full image, then everything that depends on it.
async function settle(plot) {
  state.previewAgain = false;
  const done = await render(false);
  if (done && state.pixel) explain(...state.pixel);
  if (plot) refreshPlots();
}

// ---- controls --------------------------------------------------------------

const fmt = (v) => (Math.abs(v) >= 100 ? v.toFixed(1) : Math.abs(v) >= 10 ? v.toFixed(2) : v.toFixed(3)).replace(/\.?0+$/, "") || "0";
const decimals = (step) => Math.max(0, -Math.floor(Math.log10(step || 1) + 1e-9));
const round = (v, step) => Number(v.toFixed(decimals(step) + 1));
const toHex = (rgb) => "#" + rgb.map((c) => Math.round(Math.min(1, Math.max(0, c)) * 255).toString(16).padStart(2, "0")).join("");
const fromHex = (hex) => [1, 3, 5].map((i) => Number((parseInt(hex.slice(i, i + 2), 16) / 255).toFixed(4)));

function slider(control, value, onInput, onChange) {
  const input = document.createElement("input");
  input.type = "range";
  input.min = control.min;
  input.max = control.max;
  input.step = control.step;
  input.value = value;
  const out = document.createElement("output");
  out.textContent = fmt(value);
  input.addEventListener("input", () => { out.textContent = fmt(Number(input.value)); onInput(round(Number(input.value), control.step)); });
  input.addEventListener("change", () => onChange(round(Number(input.value), control.step)));
  return [input, out];
}

function buildControl(control, folder) {
  const row = document.createElement("div");
  row.className = "row";
  const label = document.createElement("label");
  label.textContent = control.label;
  label.title = control.id;
  row.append(label);
  const set = (v) => { state.values[control.id] = v; };
  const input = (v) => { set(v); preview(); };
  const change = (v) => { set(v); settle(Boolean(control.plot)); };
  switch (control.kind) {
    case "number":
    case "integer": {
      const [range, out] = slider(control, control.value, input, change);
      range.dataset.id = control.id;
      range.setAttribute("aria-label", control.label);
      row.append(range, out);
      break;
    }
    case "bool": {
      row.classList.add("bool");
      const box = document.createElement("input");
      box.type = "checkbox";
      box.checked = control.value;
      box.dataset.id = control.id;
      box.addEventListener("change", () => change(box.checked));
      row.append(box);
      break;
    }
    case "choice": {
      const select = document.createElement("select");
      for (const option of control.options) select.add(new Option(option, option, false, option === control.value));
      select.dataset.id = control.id;
      select.addEventListener("change", () => change(select.value));
      row.append(select);
      break;
    }
    case "color": {
      const picker = document.createElement("input");
      picker.type = "color";
      picker.value = toHex(control.value);
      picker.dataset.id = control.id;
      picker.addEventListener("input", () => input(fromHex(picker.value)));
      picker.addEventListener("change", () => change(fromHex(picker.value)));
      const out = document.createElement("output");
      out.textContent = control.value.map(fmt).join(" ");
      picker.addEventListener("input", () => { out.textContent = fromHex(picker.value).map(fmt).join(" "); });
      const pair = document.createElement("div");
      pair.className = "colour";
      pair.append(picker, out);
      row.append(pair);
      break;
    }
    case "vec3": {
      row.classList.add("vec");
      const triple = document.createElement("div");
      triple.className = "triple";
      const names = /position|direction/.test(control.id) ? ["x", "y", "z"] : ["r", "g", "b"];
      const vec = [...control.value];
      names.forEach((name, i) => {
        const line = document.createElement("div");
        const tag = document.createElement("span");
        tag.textContent = name;
        const [range, out] = slider(
          control,
          vec[i],
          (v) => { vec[i] = v; input([...vec]); },
          (v) => { vec[i] = v; change([...vec]); },
        );
        range.dataset.id = `${control.id}.${name}`;
        range.setAttribute("aria-label", `${control.label} ${name}`);
        line.append(tag, range, out);
        triple.append(line);
      });
      row.append(triple);
      break;
    }
  }
  folder.append(row);
}

function buildControls(scene) {
  const aside = $("controls");
  aside.replaceChildren();
  const folders = new Map();
  for (const control of scene.controls) {
    state.values[control.id] = control.value;
    let folder = folders.get(control.group);
    if (!folder) {
      folder = document.createElement("details");
      folder.open = !control.group.startsWith("Material") || folders.size < 1;
      const summary = document.createElement("summary");
      summary.textContent = control.group;
      folder.append(summary);
      folders.set(control.group, folder);
      aside.append(folder);
    }
    buildControl(control, folder);
  }
  // The plots beside the controls they depend on.
  for (const [group, folder] of folders) {
    const kind = group === "Depth cue" ? "depth-cue" : group.startsWith("Light") && scene.controls.some((c) => c.group === group && c.plot === "attenuation") ? "attenuation" : null;
    if (!kind) continue;
    const img = document.createElement("img");
    img.className = "plot";
    img.dataset.plot = kind;
    img.alt = kind === "depth-cue" ? "s_o(z), the depth cue's scale" : "f_att(d) of the point lights";
    img.title = "click to open the plot at full size";
    const link = document.createElement("a");
    link.className = "plot-link";
    link.target = "_blank";
    link.dataset.plot = kind;
    link.append(img);
    folder.append(link);
  }
  // Materials after the first start closed, to keep the list short.
  let first = true;
  for (const [group, folder] of folders) {
    if (group.startsWith("Material")) { folder.open = first; first = false; }
  }
}

async function refreshPlots() {
  for (const kind of ["attenuation", "depth-cue"]) {
    const imgs = document.querySelectorAll(`img[data-plot="${kind}"]`);
    const links = document.querySelectorAll(`a[data-plot="${kind}"]`);
    if (!imgs.length) continue;
    // Without depth cueing there is no s_o(z) to plot (the server says 404).
    if (kind === "depth-cue" && state.values["depth_cue.enabled"] === false) {
      imgs.forEach((img) => { img.hidden = true; });
      continue;
    }
    try {
      const response = await post(`/api/plot/${kind}`, { values: state.values });
      const url = URL.createObjectURL(await response.blob());
      if (state.plotUrls[kind]) URL.revokeObjectURL(state.plotUrls[kind]);
      state.plotUrls[kind] = url;
      imgs.forEach((img) => { img.src = url; img.hidden = false; });
      links.forEach((a) => { a.href = url; });
    } catch {
      imgs.forEach((img) => { img.hidden = true; }); // e.g. depth cueing switched off
    }
  }
}

// ---- explanation -----------------------------------------------------------

const v3 = (v) => (v ? `(${v.map(fmt).join(", ")})` : "—");
const swatch = (rgb) => `<span class="swatch" style="background:${toHex(rgb)}"></span>`;
const esc = (s) => String(s).replace(/[&<>"']/g, (c) => `&#${c.charCodeAt(0)};`);
const row = (symbol, value, note = "") => `<tr><th><span class="sym">${symbol}</span></th><td>${value}</td><td>${note}</td></tr>`;

function lightRows(light) {
  const rows = [];
  const spec = light.specular_model === "blinn" ? ["N·H", light.n_dot_h, "H", light.half] : ["R·V", light.r_dot_v, "R", light.reflected];
  rows.push(row(`L<sub>${light.index}</sub>`, v3(light.to_light), light.kind));
  rows.push(row("d", typeof light.distance === "number" ? fmt(light.distance) : esc(light.distance ?? "—")));
  rows.push(row("f<sub>att</sub>(d)", light.attenuation == null ? "—" : fmt(light.attenuation)));
  rows.push(row("N·L", `${fmt(light.n_dot_l)} <span class="note">θ = ${fmt(light.theta_degrees)}°</span>`));
  if (spec[1] != null) {
    rows.push(row(spec[2], v3(spec[3])));
    const factor = light.specular_factor != null ? ` <span class="note">(${spec[0]})<sup>n</sup> = ${fmt(light.specular_factor)}</span>` : "";
    rows.push(row(spec[0], fmt(spec[1]) + factor));
  }
  if (light.visible === false) rows.push(row("visible", "no (in shadow)"));
  rows.push(row("f<sub>att</sub>·I<sub>p</sub>·k<sub>d</sub>·max(N·L, 0)", swatch(light.diffuse) + v3(light.diffuse)));
  rows.push(row("f<sub>att</sub>·I<sub>p</sub>·k<sub>s</sub>·spec", swatch(light.specular) + v3(light.specular)));
  return rows.join("");
}

function renderExplanation(data) {
  const e = data.explanation;
  const samples = e.samples;
  const s = samples[Math.min(state.sample, samples.length - 1)];
  let html = `<p><b>pixel (${e.pixel.join(", ")})</b> · ${esc(e.backend)} · ${esc(e.shading)} · ${samples.length} sample${samples.length > 1 ? "s" : ""}</p>`;
  html += `<table>${row("I", swatch(e.clamped) + v3(e.value), "the pixel")}${row("", `8-bit (${e.rgb8.join(", ")})`)}</table>`;
  if (samples.length > 1) {
    html += `<select id="sample-select" aria-label="sample">${samples.map((x, i) => `<option value="${i}" ${i === state.sample ? "selected" : ""}>sample ${i + 1} at (${x.offset.map(fmt).join(", ")})</option>`).join("")}</select>`;
  }
  if (!s.hit) {
    html += `<p>The ray misses every object: the background ${v3(s.value)}, not depth-cued.</p>`;
  } else {
    const h = s.hit;
    const m = h.material || {};
    html += `<h3>${esc(h.name ?? `object ${h.object}`)} · material ${esc(m.name ?? "?")}</h3><table>`;
    html += row("P", v3(h.position)) + row("N", v3(h.normal), h.back_face ? "back face" : "") + row("V", v3(h.to_viewer)) + row("z<sub>o</sub>", fmt(h.depth));
    html += row("k<sub>a</sub>", v3(m.ka)) + row("k<sub>d</sub>", v3(m.kd)) + row("k<sub>s</sub>", v3(m.ks)) + row("n", fmt(m.shininess ?? 0));
    html += "</table>";
    if (s.interpolation) {
      const i = s.interpolation;
      html += `<p class="hint">${i.method === "flat" ? "Flat shading: the model is evaluated once, at the polygon's anchor; the terms below are that point's." : `Gouraud shading: intensities at the three vertices, interpolated with weights ${v3(i.weights)}.`}</p>`;
    }
    for (const light of s.lights) html += `<h3>light ${light.index}</h3><table>${lightRows(light)}</table>`;
    const t = s.terms;
    html += `<h3>the sum</h3><table>`;
    html += row("I<sub>a</sub>(P)", v3(s.ambient_light));
    html += row("I<sub>a</sub>·k<sub>a</sub>", swatch(t.ambient) + v3(t.ambient), "ambient");
    html += row("Σ f<sub>att</sub>·I<sub>p</sub>·k<sub>d</sub>·(N·L)", swatch(t.diffuse) + v3(t.diffuse), "diffuse");
    html += row("Σ f<sub>att</sub>·I<sub>p</sub>·k<sub>s</sub>·spec", swatch(t.specular) + v3(t.specular), "specular");
    html += row("k<sub>r</sub>·I<sub>r</sub>", swatch(t.mirror) + v3(t.mirror), "mirror");
    html += row("k<sub>e</sub>", swatch(t.emission) + v3(t.emission), "emission");
    html += `<tr class="sum"><th><span class="sym">I</span></th><td>${swatch(s.intensity)}${v3(s.intensity)}</td><td>before depth cueing</td></tr></table>`;
    if (s.depth_cue) {
      const c = s.depth_cue;
      html += `<h3>depth cue</h3><table>${row("z<sub>o</sub>", fmt(c.z))}${row("s<sub>o</sub>", fmt(c.s))}${row("I<sub>dc</sub>", swatch(c.color) + v3(c.color))}`;
      html += `<tr class="sum"><th><span class="sym">I′ = s<sub>o</sub>·I + (1 − s<sub>o</sub>)·I<sub>dc</sub></span></th><td>${swatch(s.value)}${v3(s.value)}</td><td></td></tr></table>`;
    } else {
      html += `<p class="hint">No depth cueing here: I′ = I = ${v3(s.value)}.</p>`;
    }
  }
  const box = $("explanation");
  box.innerHTML = html;
  box.dataset.pixel = e.pixel.join(",");
  const select = $("sample-select");
  if (select) select.addEventListener("change", () => { state.sample = Number(select.value); renderExplanation(data); });
}

async function explain(x, y) {
  state.pixel = [x, y];
  const marker = $("marker");
  const img = $("image");
  marker.style.left = `${((x + 0.5) / state.scene.width) * img.clientWidth}px`;
  marker.style.top = `${((y + 0.5) / state.scene.height) * img.clientHeight}px`;
  marker.hidden = false;
  try {
    const response = await post("/api/explain", { x, y, values: state.values });
    renderExplanation(await response.json());
    showError(null);
  } catch (error) {
    showError(error);
  }
}

// ---- saving ----------------------------------------------------------------

function download(blob, name) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}

async function saveToml() {
  try {
    const response = await post("/api/scene.toml", { values: state.values });
    const name = /filename="([^"]+)"/.exec(response.headers.get("content-disposition") || "")?.[1] || "scene.toml";
    download(await response.blob(), name);
  } catch (error) {
    showError(error);
  }
}

let saveGeneration = 0;
async function savePng() {
  try {
    const image = $("image-select").value;
    const response = await post("/api/render", { client: `${client}-save`, generation: ++saveGeneration, preview: false, image, values: state.values });
    if (response.status === 204) return;
    download(await response.blob(), image === "image" ? "illume.png" : `illume.${image}.png`);
  } catch (error) {
    showError(error);
  }
}

// What the scene's mesh, material and texture files got wrong and the loader
// repaired (SPEC §6), as `illume render` prints them on stderr.
function showWarnings(warnings) {
  const list = $("warnings");
  list.replaceChildren(...warnings.map((w) => {
    const item = document.createElement("li");
    item.textContent = `warning: ${w.text}`;
    return item;
  }));
  list.hidden = warnings.length === 0;
}

// ---- start -----------------------------------------------------------------

async function start() {
  try {
    const response = await fetch("/api/scene");
    state.scene = await response.json();
  } catch (error) {
    showError(error);
    return;
  }
  $("scene-name").textContent = `— ${state.scene.name}`;
  showWarnings(state.scene.warnings || []);
  document.title = `illume serve — ${state.scene.name}`;
  const select = $("image-select");
  for (const name of state.scene.images) select.add(new Option(name === "image" ? "the image" : `term: ${name}`, name));
  select.addEventListener("change", () => settle(false));
  buildControls(state.scene);
  $("image").addEventListener("click", (event) => {
    const img = event.currentTarget;
    const rect = img.getBoundingClientRect();
    const x = Math.floor(((event.clientX - rect.left) / rect.width) * state.scene.width);
    const y = Math.floor(((event.clientY - rect.top) / rect.height) * state.scene.height);
    state.sample = 0;
    explain(Math.min(Math.max(x, 0), state.scene.width - 1), Math.min(Math.max(y, 0), state.scene.height - 1));
  });
  $("save-toml").addEventListener("click", saveToml);
  $("save-png").addEventListener("click", savePng);
  await settle(true);
}

start();
