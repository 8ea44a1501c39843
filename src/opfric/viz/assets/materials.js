// opfric: added to both viewer pages (the exported file, and the live page opfric's
// meshcat server serves). meshcat merges the parts of a COLLADA mesh into one geometry
// with one material per part, but a part with several materials gets a nested list, and
// three.js then draws nothing of it (the UR5's joint housings vanish). Such a part is
// given its first material instead, after every command the viewer applies.
(function () {
  function flatten(object) {
    object.traverse(function (o) {
      if (Array.isArray(o.material) && o.material.some(Array.isArray)) {
        o.material = o.material.map(function (m) { return Array.isArray(m) ? m[0] : m; });
      }
    });
  }
  var handle = viewer.handle_command_bytearray.bind(viewer);
  viewer.handle_command_bytearray = function (bytes) {
    handle(bytes);
    flatten(viewer.scene);
  };
})();
