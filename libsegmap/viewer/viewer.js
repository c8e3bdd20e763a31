// segmap viewer (docs/viewer.md): draws what segmap-localize wrote into data/ beside this page.
// data/scene.js calls segmapViewer.scene({...}) (trajectories, closures, counts); then data/0000.js, 0001.js, ...
// call segmapViewer.chunk({...}) one after another (each is loaded when the previous one has been drawn), so the
// page is interactive from the first chunk. Buffers are base64: float32 x y z relative to scene.origin, uint32
// mesh indices. Segments come in the order in which they appear on the timeline, so that the part of every
// layer drawn at scan t is a prefix of its buffers (a draw range).
(function () {
  'use strict';

  // The semantic classes (names, colours) come with the scene: scene.classes[c + 1] for class c, [0] unknown.
  function semanticClass(c) {
    var k = state.scene.classes;
    return c >= 0 && c + 1 < k.length ? k[c + 1] : k[0];
  }
  var TRAJECTORY_COLOURS = { ground_truth: 0x2ca02c, odometry: 0xff7f0e, corrected: 0x1f5fd6 };
  var HEIGHT_RAMP = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
  var PICK_TOLERANCE_PX = 5, CENTROID_TOLERANCE_PX = 25;

  var params = new URLSearchParams(window.location.search);
  var selftest = params.get('selftest') === '1';

  var state = {
    scene: null, chunks: [], colour: 'segment', scan: 0, scans: 1, loaded: false, failed: null,
    closureScans: [], selected: null, playing: null, framed: false,
    timing: { scene_ms: null, first_part_ms: null, loaded_ms: null }  // performance.now(): since navigation start
  };
  var three = null;  // renderer, scene, camera, controls, groups, materials

  function $(id) { return document.getElementById(id); }
  function pad4(i) { var s = String(i); while (s.length < 4) s = '0' + s; return s; }
  function fmt(x, digits) { return Number(x).toFixed(digits === undefined ? 2 : digits); }

  function decode(b64, Type) {
    if (!b64) return new Type(0);
    var bin = window.atob(b64), n = bin.length, bytes = new Uint8Array(n);
    for (var i = 0; i < n; ++i) bytes[i] = bin.charCodeAt(i);
    if (n % Type.BYTES_PER_ELEMENT !== 0) throw new Error('a buffer of ' + n + ' bytes is not a whole number of values');
    return new Type(bytes.buffer);
  }

  // Index of the first element of the sorted `a` greater than `x`.
  function upperBound(a, x) {
    var lo = 0, hi = a.length;
    while (lo < hi) {
      var mid = (lo + hi) >> 1;
      if (a[mid] <= x) lo = mid + 1; else hi = mid;
    }
    return lo;
  }

  function prefixSums(counts) {
    var out = new Array(counts.length + 1);
    out[0] = 0;
    for (var i = 0; i < counts.length; ++i) out[i + 1] = out[i] + counts[i];
    return out;
  }

  function heightColour(z, out, k) {
    var r = state.scene.z_range, t = (z - r[0]) / (r[1] - r[0]);
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    var f = t * (HEIGHT_RAMP.length - 1), i = Math.min(HEIGHT_RAMP.length - 2, Math.floor(f)), u = f - i;
    for (var d = 0; d < 3; ++d) out[k + d] = Math.round(HEIGHT_RAMP[i][d] * (1 - u) + HEIGHT_RAMP[i + 1][d] * u);
  }

  function segmentColour(ch, s) {
    if (state.colour === 'class') {
      return semanticClass(ch.cls[s]).colour;
    }
    return [ch.color[3 * s], ch.color[3 * s + 1], ch.color[3 * s + 2]];
  }

  // The colours of one layer of a chunk in the current colour mode.
  function colours(ch, layer) {
    var L = ch.layers[layer], out = new Uint8Array(L.positions.length), k = 0;
    for (var s = 0; s < ch.n; ++s) {
      var c = segmentColour(ch, s), n = L.counts[s];
      for (var j = 0; j < n; ++j, k += 3) {
        if (state.colour === 'height') heightColour(L.positions[k + 2], out, k);
        else { out[k] = c[0]; out[k + 1] = c[1]; out[k + 2] = c[2]; }
      }
    }
    return out;
  }

  function setStatus(text) { $('status').textContent = text; }

  function fail(message) {
    if (state.failed) return;
    state.failed = message;
    var st = $('status');
    st.textContent = 'error: ' + message;
    st.style.color = '#ff6b6b';
    if (selftest) $('selftest').textContent = JSON.stringify({ error: message });
  }

  var renderPending = false;
  function requestRender() {
    if (renderPending || !three) return;
    renderPending = true;
    window.requestAnimationFrame(function () { renderPending = false; render(); });
  }
  function render() { three.renderer.render(three.scene, three.camera); }
  // While the parts arrive: draw after parts 1, 2, 4, 8, ... (and at the end), so that drawing the growing map
  // costs at most about twice drawing it once (software WebGL takes about a second for a few million points).
  function renderWhileLoading() {
    var n = state.chunks.length;
    if ((n & (n - 1)) === 0) requestRender();
  }

  function initThree() {
    var renderer;
    try {
      renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: selftest });
    } catch (e) {
      throw new Error('WebGL is not available in this browser (' + e.message + ')');
    }
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    renderer.setSize(window.innerWidth, window.innerHeight);
    renderer.setClearColor(0x101418);
    $('view').appendChild(renderer.domElement);
    var scene = new THREE.Scene();
    var camera = new THREE.PerspectiveCamera(55, window.innerWidth / window.innerHeight, 0.1, 10000);
    camera.up.set(0, 0, 1);
    var controls = new THREE.OrbitControls(camera, renderer.domElement);
    controls.screenSpacePanning = true;
    controls.addEventListener('change', requestRender);
    scene.add(new THREE.HemisphereLight(0xffffff, 0x303030, 0.85));
    var sun = new THREE.DirectionalLight(0xffffff, 0.55);
    sun.position.set(0.4, -0.6, 1);
    scene.add(sun);
    var groups = {};
    ['map', 'reconstruction', 'mesh', 'trajectories', 'closures', 'marker'].forEach(function (g) {
      groups[g] = new THREE.Group();
      scene.add(groups[g]);
    });
    var size = parseFloat($('point-size').value);
    three = {
      renderer: renderer, scene: scene, camera: camera, controls: controls, groups: groups, trajectories: {},
      materials: {
        map: new THREE.PointsMaterial({ size: size, sizeAttenuation: false, vertexColors: THREE.VertexColors }),
        reconstruction: new THREE.PointsMaterial({ size: size, sizeAttenuation: false, vertexColors: THREE.VertexColors }),
        mesh: new THREE.MeshLambertMaterial({ vertexColors: THREE.VertexColors, side: THREE.DoubleSide })
      }
    };
    fitCamera(camera);
    window.addEventListener('resize', function () {
      fitCamera(camera);
      renderer.setSize(window.innerWidth, window.innerHeight);
      requestRender();
    });
    // A click (press and release within a few pixels) picks; a drag orbits (OrbitControls).
    var down = null;
    renderer.domElement.addEventListener('pointerdown', function (e) { down = [e.clientX, e.clientY]; });
    renderer.domElement.addEventListener('pointerup', function (e) {
      if (down && Math.abs(e.clientX - down[0]) + Math.abs(e.clientY - down[1]) < 5) pickAt(e.clientX, e.clientY);
      down = null;
    });
  }

  // The view's centre in the middle of the part of the window right of the panel (on a wide window).
  function fitCamera(camera) {
    var w = window.innerWidth, h = window.innerHeight, off = w > 800 ? $('panel').offsetWidth + 16 : 0;
    camera.aspect = (w + off) / h;
    if (off) camera.setViewOffset(w + off, h, 0, 0, w, h); else camera.clearViewOffset();
    camera.updateProjectionMatrix();
  }

  function frameCamera(box) {
    if (box.isEmpty()) return;
    var c = box.getCenter(new THREE.Vector3()), s = box.getSize(new THREE.Vector3());
    var r = Math.max(10, s.x, s.y, s.z);
    var cam = three.camera;
    cam.near = r / 2000;
    cam.far = r * 20;
    cam.position.set(c.x, c.y - 0.75 * r, c.z + 0.75 * r);
    cam.updateProjectionMatrix();
    three.controls.target.copy(c);
    three.controls.update();
    state.framed = true;
  }

  function lineGeometry(positions, colours) {
    var g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(positions, 3));
    if (colours) g.setAttribute('color', new THREE.BufferAttribute(colours, 3, true));
    return g;
  }

  // Closure colour: green at 0 m, yellow at half the correctness radius, red beyond it; grey without truth.
  function errorColour(e, within) {
    if (e === null || e === undefined) return [150, 150, 150];
    var t = Math.min(1, e / within);
    return t < 0.5 ? [Math.round(60 + 390 * t), 200, 60] : [255, Math.round(200 - 340 * (t - 0.5)), 60];
  }

  function addScene(d) {
    state.timing.scene_ms = Math.round(window.performance.now());
    state.scene = d;
    state.scans = Math.max(1, d.scans);
    $('title').textContent = d.title || 'segmap viewer';
    var box = new THREE.Box3();
    Object.keys(TRAJECTORY_COLOURS).forEach(function (key) {
      var b64 = d.trajectories[key];
      var label = $('layer-' + key).parentNode;
      if (!b64) { label.style.display = 'none'; return; }
      var pos = decode(b64, Float32Array);
      var line = new THREE.Line(lineGeometry(pos), new THREE.LineBasicMaterial({ color: TRAJECTORY_COLOURS[key] }));
      line.userData.points = pos.length / 3;
      three.groups.trajectories.add(line);
      three.trajectories[key] = line;
      line.geometry.computeBoundingBox();
      box.union(line.geometry.boundingBox);
    });
    var cl = d.closures, lines = decode(cl.lines, Float32Array), n = cl.scan.length;
    if (lines.length !== 6 * n) throw new Error('data/scene.js: ' + lines.length / 6 + ' closure lines for ' + n + ' closures');
    var cols = new Uint8Array(6 * n);
    for (var i = 0; i < n; ++i) {
      var c = errorColour(cl.error_m[i], d.correct_within_m);
      for (var j = 0; j < 6; ++j) cols[6 * i + j] = c[j % 3];
    }
    three.closures = new THREE.LineSegments(lineGeometry(lines, cols),
                                            new THREE.LineBasicMaterial({ vertexColors: THREE.VertexColors }));
    three.groups.closures.add(three.closures);
    state.closureScans = cl.scan;
    $('closure-kind').textContent = d.closure_kind + 's';
    $('n-closures').textContent = '(' + n + ')';
    $('closure-legend').innerHTML = 'green 0 m &rarr; red &ge; ' + d.correct_within_m + ' m error, grey: no truth';
    var slider = $('scan');
    slider.max = String(state.scans - 1);
    slider.value = slider.max;
    state.scan = state.scans - 1;
    frameCamera(box);
    updateScan();
    setStatus('loading the map: 0 of ' + d.chunks + ' parts');
    loadChunk(0);
  }

  function loadChunk(i) {
    if (state.failed) return;
    if (i >= state.scene.chunks) { finished(); return; }
    var s = document.createElement('script');
    s.src = 'data/' + pad4(i) + '.js';
    s.onerror = function () { fail('data/' + pad4(i) + '.js could not be loaded'); };
    document.body.appendChild(s);
  }

  function addChunk(c) {
    var name = 'data/' + pad4(c.index) + '.js';
    if (c.index !== state.chunks.length) throw new Error(name + ': part ' + c.index + ' arrived in place of ' + state.chunks.length);
    var seg = c.segments, n = seg.id.length;
    var ch = {
      index: c.index, n: n, id: seg.id, cls: seg['class'], frame: seg.frame, appear: seg.appear, size: seg.size,
      observed: seg.observed, centroid: seg.centroid, color: seg.color, layers: {}, objects: {}
    };
    var specs = [
      ['map', seg.points, c.positions, three.materials.map],
      ['reconstruction', seg.reconstruction, c.reconstruction, three.materials.reconstruction],
      ['mesh', seg.vertices, c.mesh_positions, three.materials.mesh]
    ];
    specs.forEach(function (sp) {
      var layer = sp[0], pos = decode(sp[2], Float32Array), starts = prefixSums(sp[1]);
      if (pos.length !== 3 * starts[n])
        throw new Error(name + ': the ' + layer + ' holds ' + pos.length / 3 + ' points, its segments ' + starts[n]);
      ch.layers[layer] = { counts: sp[1], starts: starts, positions: pos };
      if (starts[n] === 0) return;
      var g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.BufferAttribute(pos, 3));
      ch.layers[layer].colour = new THREE.BufferAttribute(colours(ch, layer), 3, true);
      g.setAttribute('color', ch.layers[layer].colour);
      var obj;
      if (layer === 'mesh') {
        var idx = decode(c.mesh_indices, Uint32Array), tri = prefixSums(seg.triangles);
        if (idx.length !== 3 * tri[n]) throw new Error(name + ': ' + idx.length / 3 + ' mesh triangles, its segments ' + tri[n]);
        for (var k = 0; k < idx.length; ++k)
          if (idx[k] >= starts[n]) throw new Error(name + ': mesh index ' + idx[k] + ' beyond its ' + starts[n] + ' vertices');
        g.setIndex(new THREE.BufferAttribute(idx, 1));
        g.computeVertexNormals();
        ch.layers[layer].triangleStarts = tri;
        obj = new THREE.Mesh(g, sp[3]);
      } else {
        obj = new THREE.Points(g, sp[3]);
      }
      ch.objects[layer] = obj;
      three.groups[layer].add(obj);
    });
    state.chunks.push(ch);
    if (state.timing.first_part_ms === null) state.timing.first_part_ms = Math.round(window.performance.now());
    if (!state.framed && ch.objects.map) {
      ch.objects.map.geometry.computeBoundingBox();
      frameCamera(ch.objects.map.geometry.boundingBox);
    }
    applyScan(ch);
  }

  // The segments of a chunk drawn at the current scan, and the draw ranges of its layers.
  function applyScan(ch) {
    var k = upperBound(ch.appear, state.scan);
    ch.visible = k;
    ['map', 'reconstruction'].forEach(function (layer) {
      if (ch.objects[layer]) ch.objects[layer].geometry.setDrawRange(0, ch.layers[layer].starts[k]);
    });
    if (ch.objects.mesh) ch.objects.mesh.geometry.setDrawRange(0, 3 * ch.layers.mesh.triangleStarts[k]);
  }

  function updateScan() {
    var t = state.scan, d = state.scene;
    Object.keys(three.trajectories).forEach(function (key) {
      var line = three.trajectories[key];
      line.geometry.setDrawRange(0, Math.min(line.userData.points, t + 1));
    });
    var m = upperBound(state.closureScans, t);
    three.closures.geometry.setDrawRange(0, 2 * m);
    state.chunks.forEach(applyScan);
    var frame = d.frames.length > t ? d.frames[t] : t;
    $('scan-label').textContent = 'scan ' + (t + 1) + ' of ' + state.scans + ' (frame ' + frame + '), ' + m + ' ' +
                                  d.closure_kind + 's so far';
    updateCounts();
    requestRender();
  }

  function drawn(layer) {
    var total = 0;
    state.chunks.forEach(function (ch) { if (ch.objects[layer]) total += ch.objects[layer].geometry.drawRange.count; });
    return total;
  }

  function updateCounts() {
    var c = state.scene.counts;
    $('n-map').textContent = '(' + drawn('map') + ' of ' + c.points_total + ' points)';
    $('n-reconstruction').textContent = '(' + drawn('reconstruction') + ' of ' + c.reconstruction_total + ')';
    $('n-mesh').textContent = '(' + drawn('mesh') / 3 + ' of ' + c.mesh_triangles_total + ' triangles)';
  }

  function recolour() {
    state.chunks.forEach(function (ch) {
      Object.keys(ch.objects).forEach(function (layer) {
        var a = ch.layers[layer].colour;
        a.array.set(colours(ch, layer));
        a.needsUpdate = true;
      });
    });
    requestRender();
  }

  // The segment under the pointer: the nearest drawn map (or reconstruction) point within a few pixels, else
  // the nearest drawn segment centroid within CENTROID_TOLERANCE_PX; null when none.
  function pickAt(clientX, clientY) {
    var rect = three.renderer.domElement.getBoundingClientRect();
    var px = clientX - rect.left, py = clientY - rect.top, w = rect.width, h = rect.height;
    var cam = three.camera;
    cam.updateMatrixWorld();
    var e = new THREE.Matrix4().multiplyMatrices(cam.projectionMatrix, cam.matrixWorldInverse).elements;
    function project(x, y, z, out) {
      var cw = e[3] * x + e[7] * y + e[11] * z + e[15];
      if (cw <= 0) return false;
      out[0] = ((e[0] * x + e[4] * y + e[8] * z + e[12]) / cw * 0.5 + 0.5) * w;
      out[1] = (0.5 - (e[1] * x + e[5] * y + e[9] * z + e[13]) / cw * 0.5) * h;
      out[2] = cw;
      return true;
    }
    var best = null, bestDepth = Infinity, p = [0, 0, 0];
    state.chunks.forEach(function (ch) {
      ['map', 'reconstruction'].forEach(function (layer) {
        var obj = ch.objects[layer];
        if (!obj || !three.groups[layer].visible) return;
        var pos = ch.layers[layer].positions, count = obj.geometry.drawRange.count;
        count = Math.min(count, pos.length / 3);
        for (var i = 0; i < count; ++i) {
          if (!project(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2], p)) continue;
          if (Math.abs(p[0] - px) <= PICK_TOLERANCE_PX && Math.abs(p[1] - py) <= PICK_TOLERANCE_PX && p[2] < bestDepth) {
            bestDepth = p[2];
            best = { ch: ch, s: upperBound(ch.layers[layer].starts, i) - 1, how: layer + ' point' };
          }
        }
      });
    });
    if (!best) {
      var bestD = CENTROID_TOLERANCE_PX;
      state.chunks.forEach(function (ch) {
        for (var s = 0; s < ch.visible; ++s) {
          if (!project(ch.centroid[3 * s], ch.centroid[3 * s + 1], ch.centroid[3 * s + 2], p)) continue;
          var dd = Math.hypot(p[0] - px, p[1] - py);
          if (dd < bestD) { bestD = dd; best = { ch: ch, s: s, how: 'centroid' }; }
        }
      });
    }
    select(best);
    return best;
  }

  // The camera close above segment s of chunk ch, looking at it.
  function focusOn(ch, s) {
    var L = ch.layers.map, box = new THREE.Box3();
    for (var i = L.starts[s]; i < L.starts[s + 1]; ++i)
      box.expandByPoint(new THREE.Vector3(L.positions[3 * i], L.positions[3 * i + 1], L.positions[3 * i + 2]));
    var c = new THREE.Vector3(ch.centroid[3 * s], ch.centroid[3 * s + 1], ch.centroid[3 * s + 2]);
    var size = box.isEmpty() ? new THREE.Vector3(2, 2, 2) : box.getSize(new THREE.Vector3());
    var r = Math.max(2, size.x, size.y, size.z);
    three.camera.position.set(c.x, c.y - 0.3 * r, c.z + 1.5 * r);
    three.controls.target.copy(c);
    three.controls.update();
  }

  function select(hit) {
    var marker = three.groups.marker;
    while (marker.children.length) marker.remove(marker.children[0]);
    if (!hit) {
      state.selected = null;
      $('info').textContent = 'No segment there.';
      requestRender();
      return;
    }
    var ch = hit.ch, s = hit.s, o = state.scene.origin, L = ch.layers.map;
    var cls = ch.cls[s], obs = ch.observed[s];
    state.selected = { id: ch.id[s], chunk: ch.index, segment: s, how: hit.how };
    var box = new THREE.Box3();
    for (var i = L.starts[s]; i < L.starts[s + 1]; ++i)
      box.expandByPoint(new THREE.Vector3(L.positions[3 * i], L.positions[3 * i + 1], L.positions[3 * i + 2]));
    var c = new THREE.Vector3(ch.centroid[3 * s], ch.centroid[3 * s + 1], ch.centroid[3 * s + 2]);
    if (box.isEmpty()) box.setFromCenterAndSize(c, new THREE.Vector3(1, 1, 1));
    marker.add(new THREE.Box3Helper(box.expandByScalar(0.2), 0xffffff));
    var frames = obs.length > 40 ? obs.slice(0, 40).join(', ') + ', ...' : obs.join(', ');
    var appear = ch.appear[s], d = state.scene;
    $('info').innerHTML = '';
    var lines = [
      ['segment ', String(ch.id[s])],
      ['class: ', semanticClass(cls).name + (cls >= 0 && cls + 1 < state.scene.classes.length ? ' (semantic head)' : '')],
      ['size: ', ch.size[s] + ' points (' + L.counts[s] + ' drawn, ' + ch.layers.reconstruction.counts[s] +
                 ' decoded)'],
      ['observations: ', obs.length + (obs.length ? ', in frames ' + frames : '')],
      ['described in frame ', ch.frame[s] + '; on the timeline from scan ' + (appear + 1) + ' (frame ' +
                              (d.frames.length > appear ? d.frames[appear] : appear) + ')'],
      ['centroid: ', fmt(c.x + o[0]) + ', ' + fmt(c.y + o[1]) + ', ' + fmt(c.z + o[2]) + ' m']
    ];
    lines.forEach(function (l, k) {
      var b = document.createElement(k === 0 ? 'b' : 'span');
      b.textContent = l[0] + l[1] + '\n';
      $('info').appendChild(b);
    });
    requestRender();
  }

  function finished() {
    state.loaded = true;
    requestRender();
    state.timing.loaded_ms = Math.round(window.performance.now());
    var c = state.scene.counts;
    var sub = c.points < c.points_total ? ' (level of detail: ' + c.points + ' of ' + c.points_total + ' points)' : '';
    setStatus(c.segments + ' segments, ' + c.points + ' points' + sub + ', ' + c.closures + ' ' +
              state.scene.closure_kind + 's; loaded in ' + fmt(state.timing.loaded_ms / 1000, 1) + ' s');
    if (selftest) window.setTimeout(runSelftest, 0);
  }

  // ?selftest=1[&pick=ID]: with every part loaded and the whole drive shown, one frame drawn, the counts drawn
  // and a click on a segment (ID, or the one with the most drawn points) through the pick code path; the
  // result as JSON in <pre id="selftest">.
  function runSelftest() {
    state.scan = state.scans - 1;
    $('scan').value = String(state.scan);
    updateScan();
    render();
    var info = three.renderer.info.render;
    var result = {
      chunks: state.chunks.length,
      drawn: {
        map_points: drawn('map'), reconstruction_points: drawn('reconstruction'), mesh_triangles: drawn('mesh') / 3,
        closure_lines: three.closures.geometry.drawRange.count / 2,
        trajectory_points: Object.keys(three.trajectories).reduce(function (a, k) {
          return a + Math.min(three.trajectories[k].userData.points, three.trajectories[k].geometry.drawRange.count);
        }, 0),
        trajectories: Object.keys(three.trajectories).sort()
      },
      renderer: { points: info.points, lines: info.lines, triangles: info.triangles, calls: info.calls },
      counts: state.scene.counts,
      timing: state.timing
    };
    var want = params.get('pick'), target = null;
    if (want !== 'none') state.chunks.forEach(function (ch) {
      for (var s = 0; s < ch.n; ++s) {
        if (want !== null ? String(ch.id[s]) === want
                          : (!target || ch.layers.map.counts[s] > target.ch.layers.map.counts[target.s]))
          target = { ch: ch, s: s };
      }
    });
    if (target) {
      // As a person would: look at the segment from close by (above it), then click on its centroid.
      var ch = target.ch, s = target.s, v = new THREE.Vector3(ch.centroid[3 * s], ch.centroid[3 * s + 1], ch.centroid[3 * s + 2]);
      focusOn(ch, s);
      render();
      v.project(three.camera);
      var rect = three.renderer.domElement.getBoundingClientRect();
      var x = rect.left + (v.x * 0.5 + 0.5) * rect.width, y = rect.top + (0.5 - v.y * 0.5) * rect.height;
      var canvas = three.renderer.domElement;
      canvas.dispatchEvent(new PointerEvent('pointerdown', { clientX: x, clientY: y, bubbles: true }));
      canvas.dispatchEvent(new PointerEvent('pointerup', { clientX: x, clientY: y, bubbles: true }));
      result.pick = { target: ch.id[s], x: Math.round(x), y: Math.round(y),
                      picked: state.selected ? state.selected.id : null, how: state.selected ? state.selected.how : null,
                      info: $('info').textContent };
    }
    render();
    $('selftest').textContent = JSON.stringify(result);
    document.title = 'segmap viewer: selftest done';
  }

  function setupControls() {
    // ?layers=map,mesh,...  and  ?colour=segment|class|height  set the controls (the tests use them).
    var layers = params.get('layers'), colour = params.get('colour');
    if (layers !== null)
      ['map', 'reconstruction', 'mesh', 'closures'].forEach(function (g) { $('layer-' + g).checked = layers.split(',').indexOf(g) >= 0; });
    if (colour === 'segment' || colour === 'class' || colour === 'height') {
      state.colour = colour;
      document.querySelector('input[name=colour][value=' + colour + ']').checked = true;
    }
    Array.prototype.forEach.call(document.querySelectorAll('input[name=colour]'), function (r) {
      r.addEventListener('change', function () { state.colour = r.value; recolour(); });
    });
    ['map', 'reconstruction', 'mesh', 'closures'].forEach(function (g) {
      var box = $('layer-' + g);
      three.groups[g].visible = box.checked;
      box.addEventListener('change', function () { three.groups[g].visible = box.checked; requestRender(); });
    });
    Object.keys(TRAJECTORY_COLOURS).forEach(function (key) {
      var box = $('layer-' + key);
      box.addEventListener('change', function () {
        if (three.trajectories[key]) three.trajectories[key].visible = box.checked;
        requestRender();
      });
    });
    $('point-size').addEventListener('input', function () {
      var v = parseFloat($('point-size').value);
      three.materials.map.size = v;
      three.materials.reconstruction.size = v;
      requestRender();
    });
    $('scan').addEventListener('input', function () { state.scan = parseInt($('scan').value, 10); updateScan(); });
    $('play').addEventListener('click', function () {
      if (state.playing) { window.clearInterval(state.playing); state.playing = null; $('play').innerHTML = '&#9654;'; return; }
      if (state.scan >= state.scans - 1) state.scan = 0;
      $('play').innerHTML = '&#10074;&#10074;';
      var step = Math.max(1, Math.round(state.scans / 600));  // about 20 s for a drive
      state.playing = window.setInterval(function () {
        state.scan = Math.min(state.scans - 1, state.scan + step);
        $('scan').value = String(state.scan);
        updateScan();
        if (state.scan >= state.scans - 1) $('play').click();
      }, 33);
    });
  }

  window.segmapViewer = {
    scene: function (d) {
      try {
        if (!three) { initThree(); setupControls(); }
        addScene(d);
      } catch (e) {
        fail(e.message);
      }
    },
    chunk: function (c) {
      if (state.failed) return;
      try {
        addChunk(c);
      } catch (e) {
        fail(e.message);
        return;
      }
      setStatus('loading the map: ' + state.chunks.length + ' of ' + state.scene.chunks + ' parts');
      updateCounts();
      renderWhileLoading();
      window.setTimeout(function () { loadChunk(c.index + 1); }, 0);
    },
    fail: fail,
    pickAt: pickAt,
    state: state
  };
  window.addEventListener('error', function (e) { fail(e.message || 'script error'); });
})();
