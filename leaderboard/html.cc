#include "leaderboard/html.h"

#include <fmt/format.h>

#include "leaderboard/export.h"

namespace paw4d::board {
namespace {

// Embeds JSON in a <script> element: "</" must not appear literally.
std::string ScriptSafe(const std::string& json) {
  std::string out;
  out.reserve(json.size());
  for (std::size_t i = 0; i < json.size(); ++i) {
    if (json[i] == '<' && i + 1 < json.size() && json[i + 1] == '/') {
      out += "<\\/";
      ++i;
    } else {
      out += json[i];
    }
  }
  return out;
}

Json SequencesJson(const std::vector<MethodResult>& results, const OverlayIndex& overlays) {
  Json sequences = Json::object();
  for (const MethodResult& r : results)
    for (const SequenceResult& s : r.sequences) {
      Json& entry = sequences[s.name];
      entry["species"] = s.species;
      entry["camera_mode"] = s.camera_mode;
      entry["num_frames"] = s.num_frames;
      Json method = {{"coverage", s.coverage}, {"metrics", s.metrics}};
      if (s.extra.contains("trajectory")) method["trajectory"] = s.extra["trajectory"];
      if (auto m = overlays.find(r.method); m != overlays.end())
        if (auto q = m->second.find(s.name); q != m->second.end() && !q->second.empty()) {
          Json images = Json::array();
          for (const OverlayImage& image : q->second)
            images.push_back({{"frame", image.frame}, {"src", image.file}, {"predicted", image.predicted}});
          method["overlays"] = images;
        }
      entry["methods"][r.method] = method;
    }
  return sequences;
}

constexpr const char* kStyle = R"CSS(
body{font-family:system-ui,sans-serif;margin:2em;color:#222;max-width:1200px}
table{border-collapse:collapse;margin:1em 0}th,td{padding:4px 10px;border-bottom:1px solid #ddd;text-align:right}
th:first-child,td:first-child{text-align:left}th.sortable{cursor:pointer;user-select:none}th.sorted{background:#eef}
th.group{text-align:center;border-bottom:2px solid #888}.best{font-weight:bold}.second{text-decoration:underline}
.note{color:#a00}.small{color:#666;font-size:90%}svg{background:#fafafa;margin:4px}details{margin:4px 0}
.overlays{display:flex;flex-wrap:wrap;align-items:flex-start;gap:6px;margin:4px 0}.overlays .method{width:9em;font-weight:bold}
figure{margin:0}figcaption{font-size:80%;color:#666}img.overlay{display:block;min-width:240px;height:auto;image-rendering:pixelated}
)CSS";

constexpr const char* kScript = R"JS(
const data = JSON.parse(document.getElementById('paw4d-data').textContent);
function fmt(v, d) { return v === null || v === undefined ? '\u2013' : v.toFixed(d); }
function decimals(table, name) {
  let m = 0; for (const r of table.rows) { const c = r.metrics[name]; if (c) m = Math.max(m, Math.abs(c.mean)); }
  if (m === 0) return 3; return Math.min(5, Math.max(1, 2 - Math.floor(Math.log10(m))));
}
function renderTable(table, el, sortKey) {
  const rows = table.rows.slice();
  if (sortKey) {
    const metric = table.metrics.find(m => m.name === sortKey);
    const sign = metric && metric.direction === 'lower' ? 1 : -1;
    rows.sort((a, b) => {
      const x = a.metrics[sortKey], y = b.metrics[sortKey];
      if (!x && !y) return 0; if (!x) return 1; if (!y) return -1;
      return sign * (x.mean - y.mean);
    });
  }
  let html = '<table class="leaderboard" data-sorted="' + (sortKey || '') + '"><thead><tr><th></th>' +
             (table.rows.some(r => r.alignment) ? '<th></th>' : '');
  let groups = [];
  for (const m of table.metrics) {
    if (groups.length && groups[groups.length - 1].name === m.group) groups[groups.length - 1].n++;
    else groups.push({name: m.group, n: 1});
  }
  for (const g of groups) html += '<th class="group" colspan="' + g.n + '">' + g.name + '</th>';
  const alignment = table.rows.some(r => r.alignment);
  html += '</tr><tr><th>Method</th>' + (alignment ? '<th>Alignment</th>' : '');
  for (const m of table.metrics)
    html += '<th class="sortable' + (m.name === sortKey ? ' sorted' : '') + '" data-metric="' + m.name + '">' +
            m.label + (m.unit ? ' (' + m.unit + ')' : '') + (m.direction === 'higher' ? ' \u2191' : ' \u2193') + '</th>';
  html += '</tr></thead><tbody>';
  for (const r of rows) {
    const cov = r.coverage < 1 ? ' <span class="small">(cov ' + Math.round(100 * r.coverage) + '%)</span>' : '';
    html += '<tr data-method="' + r.method + '"><td>' + r.method + cov + '</td>' +
            (alignment ? '<td class="alignment">' + (r.alignment || '\u2013') + '</td>' : '');
    for (const m of table.metrics) {
      const c = r.metrics[m.name];
      const cls = c && c.rank === 1 ? 'best' : c && c.rank === 2 ? 'second' : '';
      const title = c ? 'CI [' + fmt(c.ci[0], 4) + ', ' + fmt(c.ci[1], 4) + '], ' + c.sequences + ' sequences' : '';
      const dagger = c && c.not_different_from_best ? '\u2020' : '';
      html += '<td class="' + cls + '" title="' + title + '">' + (c ? fmt(c.mean, decimals(table, m.name)) + dagger : '\u2013') + '</td>';
    }
    html += '</tr>';
  }
  el.innerHTML = html + '</tbody></table>';
  for (const th of el.querySelectorAll('th.sortable'))
    th.addEventListener('click', () => renderTable(table, el, th.dataset.metric));
}
function barChart(metric, tables) {
  const methods = data.overall.rows.map(r => r.method);
  const colors = ['#4e79a7','#f28e2b','#e15759','#76b7b2','#59a14f','#edc948','#b07aa1','#ff9da7'];
  let max = 0;
  for (const t of tables) for (const r of t.rows) { const c = r.metrics[metric.name]; if (c) max = Math.max(max, c.mean); }
  if (max <= 0) return '';
  const bw = 14, gap = 18, h = 120, left = 56, w = tables.length * (methods.length * bw + gap) + left + 10;
  let svg = '<svg class="chart" width="' + w + '" height="' + (h + 40) + '"><text x="4" y="12" font-size="12">' +
            metric.label + (metric.unit ? ' (' + metric.unit + ')' : '') + (metric.direction === 'higher' ? ' \u2191' : ' \u2193') + '</text>';
  // Value axis: 0, max/2 and max, with ticks and grid lines.
  svg += '<line class="axis" x1="' + (left - 4) + '" y1="16" x2="' + (left - 4) + '" y2="' + (h + 16) + '" stroke="#444"/>';
  for (const f of [0, 0.5, 1]) {
    const y = h + 16 - h * f;
    svg += '<line x1="' + (left - 8) + '" y1="' + y + '" x2="' + (w - 4) + '" y2="' + y + '" stroke="' + (f ? '#ddd' : '#444') + '"/>' +
           '<text class="tick" x="' + (left - 10) + '" y="' + (y + 4) + '" font-size="10" text-anchor="end">' +
           Number((max * f).toPrecision(3)) + '</text>';
  }
  tables.forEach((t, i) => {
    const x0 = left + i * (methods.length * bw + gap);
    t.rows.forEach((r, j) => {
      const c = r.metrics[metric.name]; if (!c) return;
      const bh = h * c.mean / max;
      svg += '<rect x="' + (x0 + j * bw) + '" y="' + (h + 16 - bh) + '" width="' + (bw - 2) + '" height="' + bh +
             '" fill="' + colors[j % colors.length] + '"><title>' + r.method + ': ' + c.mean.toFixed(4) + '</title></rect>';
    });
    svg += '<text x="' + x0 + '" y="' + (h + 32) + '" font-size="11">' + t.subset.replace('species ', '') + '</text>';
  });
  return svg + '</svg>';
}
function trajectoryPlot(methods) {
  let pts = [];
  for (const [name, m] of Object.entries(methods))
    if (m.trajectory) { pts = pts.concat(m.trajectory.gt || [], m.trajectory.pred || []); }
  if (!pts.length) return '';
  const xs = pts.map(p => p[0]), ys = pts.map(p => p[1]);
  const minx = Math.min(...xs), maxx = Math.max(...xs), miny = Math.min(...ys), maxy = Math.max(...ys);
  const s = 200 / Math.max(maxx - minx, maxy - miny, 1e-6);
  const path = (p) => p.map((q, i) => (i ? 'L' : 'M') + (10 + (q[0] - minx) * s).toFixed(1) + ' ' + (210 - (q[1] - miny) * s).toFixed(1)).join(' ');
  let svg = '<svg class="trajectory" width="220" height="220"><title>top view (x right, y up)</title>';
  let gtDone = false, k = 0;
  const colors = ['#e15759','#4e79a7','#59a14f','#f28e2b'];
  for (const [name, m] of Object.entries(methods)) {
    if (!m.trajectory) continue;
    if (!gtDone && m.trajectory.gt) { svg += '<path d="' + path(m.trajectory.gt) + '" stroke="#000" fill="none" stroke-width="2"><title>GT</title></path>'; gtDone = true; }
    if (m.trajectory.pred) svg += '<path d="' + path(m.trajectory.pred) + '" stroke="' + colors[k++ % 4] + '" fill="none"><title>' + name + '</title></path>';
  }
  return svg + '</svg>';
}
function overlayFrames(methods) {
  let html = '';
  for (const [name, m] of Object.entries(methods)) {
    if (!m.overlays) continue;
    html += '<div class="overlays" data-method="' + name + '"><span class="method">' + name + '</span>';
    for (const o of m.overlays)
      html += '<figure><img class="overlay" src="' + o.src + '" alt="' + name + ', frame ' + o.frame + '" ' +
              'onload="this.dataset.loaded=this.naturalWidth" onerror="this.dataset.broken=\'yes\'">' +
              '<figcaption>frame ' + o.frame + (o.predicted ? '' : ' (no prediction)') + '</figcaption></figure>';
    html += '</div>';
  }
  if (!html) return '';
  return '<p class="small">Overlays: GT mask contour <span style="color:#0b0">green</span>, predicted ' +
         'silhouette (as scored by IoU) <span style="color:#f0f">magenta</span>.</p>' + html;
}
const openSeq = decodeURIComponent((location.hash.match(/open=([^&]+)/) || [])[1] || '');
function renderSequences(el) {
  const names = Object.keys(data.sequences).sort();
  let html = '';
  for (const name of names) {
    const s = data.sequences[name];
    html += '<details class="sequence" data-sequence="' + name + '"' + (name === openSeq ? ' open' : '') + '><summary>' + name + ' <span class="small">' +
            s.species + ', ' + s.camera_mode + ', ' + s.num_frames + ' frames</span></summary><table><tr><th>Method</th>';
    for (const m of data.overall.metrics) html += '<th>' + m.label + '</th>';
    html += '</tr>';
    for (const [method, v] of Object.entries(s.methods)) {
      html += '<tr><td>' + method + '</td>';
      for (const m of data.overall.metrics) { const x = v.metrics[m.name]; html += '<td>' + (x === undefined ? '\u2013' : x.toFixed(4)) + '</td>'; }
      html += '</tr>';
    }
    html += '</table>' + trajectoryPlot(s.methods) + overlayFrames(s.methods) + '</details>';
  }
  el.innerHTML = html;
}
const sortKey = (location.hash.match(/sort=([^&]+)/) || [])[1] || '';
renderTable(data.overall, document.getElementById('overall'), sortKey);
const palette = ['#4e79a7','#f28e2b','#e15759','#76b7b2','#59a14f','#edc948','#b07aa1','#ff9da7'];
const legend = '<p class="small">' + data.overall.rows.map((r, j) => '<span style="display:inline-block;width:10px;height:10px;background:' +
               palette[j % palette.length] + '"></span> ' + r.method).join(' &nbsp; ') + '</p>';
document.getElementById('charts').innerHTML = legend + data.overall.metrics.map(m => barChart(m, data.per_species)).join('');
const modes = document.getElementById('modes');
for (const t of data.per_camera_mode) { const d = document.createElement('div'); d.innerHTML = '<h3>' + t.subset + '</h3><div></div>'; modes.appendChild(d); renderTable(t, d.lastChild, ''); }
renderSequences(document.getElementById('sequences'));
document.body.dataset.rendered = 'yes';
)JS";

}  // namespace

std::string ToHtml(const std::vector<MethodResult>& results, const Table& overall,
                   const std::vector<Table>& per_species, const std::vector<Table>& per_camera_mode,
                   const OverlayIndex& overlays) {
  Json data;
  data["overall"] = ToJson(overall);
  data["per_species"] = Json::array();
  for (const Table& t : per_species) data["per_species"].push_back(ToJson(t));
  data["per_camera_mode"] = Json::array();
  for (const Table& t : per_camera_mode) data["per_camera_mode"].push_back(ToJson(t));
  data["sequences"] = SequencesJson(results, overlays);
  std::string note = overall.note.empty() ? "" : "<p class=\"note\">" + overall.note + "</p>";
  return std::string("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>") + overall.title +
         "</title><style>" + kStyle + "</style></head><body>\n<h1>" + overall.title + "</h1>" + note +
         "<p class=\"small\">Sequence-weighted means over " + std::to_string(overall.num_sequences) +
         " sequences. Click a column header to sort. Best in bold, second underlined; \u2020 = not significantly "
         "different from the " + (overall.options.reference_row >= 0 ? "first row" : "best") +
         " (paired sign-flip permutation test over shared sequences, p >= " + fmt::format("{}", overall.options.alpha) +
         "). Hover a value for its bootstrap interval.</p>\n<div id=\"overall\"></div>\n<h2>Per species</h2><div id=\"charts\"></div>\n"
         "<h2>Per camera mode</h2><div id=\"modes\"></div>\n<h2>Sequences</h2><div id=\"sequences\"></div>\n"
         "<script type=\"application/json\" id=\"paw4d-data\">" +
         ScriptSafe(data.dump()) + "</script>\n<script>" + kScript + "</script>\n</body></html>\n";
}

}  // namespace paw4d::board
