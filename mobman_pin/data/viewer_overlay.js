// mobman_pin's overlay on a meshcat page (exported or served): the simulated time of the pose
// shown, read from the node meshcat/mobman/clock (its x position is t [s], animated with the
// run), and a legend of the end-effector paths when they are drawn. Colours: viz.py's
// _REFERENCE_COLOR (h*, 2ca02c) and _ACTUAL_COLOR (h, d62728).
(function () {
  "use strict";
  function node(path) {  // the scene node at path, or null (never creates one)
    var n = viewer.scene_tree;
    for (var i = 0; n && i < path.length; i++) { n = n.children[path[i]]; }
    return n || null;
  }
  function drawn(name) {  // meshcat puts a node's object in its child "<object>"
    var n = node(["meshcat", "mobman", "paths", name, "<object>"]);
    return !!(n && n.object && n.object.type !== "Group");
  }
  var box = document.createElement("div");
  box.id = "mobman-overlay";
  box.style.cssText = "position:fixed;left:12px;bottom:12px;padding:6px 10px;" +
    "background:rgba(255,255,255,0.85);color:#222;font:14px/1.5 sans-serif;" +
    "border-radius:4px;pointer-events:none;display:none";
  var clock = document.createElement("div");
  clock.id = "mobman-time";
  var legend = document.createElement("div");
  legend.id = "mobman-legend";
  legend.innerHTML = '<span style="color:#2ca02c">&#9632;</span> h* reference path &nbsp; ' +
    '<span style="color:#d62728">&#9632;</span> h end-effector path';
  box.appendChild(clock);
  box.appendChild(legend);
  document.body.appendChild(box);
  function update() {
    var time = node(["meshcat", "mobman", "clock"]);
    var paths = drawn("reference") || drawn("actual");
    clock.textContent = time ? "t = " + time.object.position.x.toFixed(2) + " s" : "";
    legend.style.display = paths ? "" : "none";
    box.style.display = (time || paths) ? "" : "none";
    window.requestAnimationFrame(update);
  }
  update();
})();
