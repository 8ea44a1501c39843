// opfric: appended to the exported page; __COMMANDS__ is replaced by the number of
// meshcat commands in it. meshcat's page decodes its commands asynchronously, in no fixed
// order; once all are applied, page.html#t=2.5 pauses the animation at t = 2.5 s of the
// run, and the scene is drawn at once (also where animation frames are throttled, as in a
// headless browser). The <html> element then gets data-opfric-loaded="true".
(function () {
  var expected = __COMMANDS__, applied = 0;
  var handle = viewer.handle_command_bytearray.bind(viewer);
  viewer.handle_command_bytearray = function (bytes) {
    handle(bytes);
    applied += 1;
    if (applied === expected) { loaded(); }
  };
  function requested() {
    var m = /[#&]t=([-+0-9.eE]+)/.exec(window.location.hash);
    return m ? parseFloat(m[1]) : null;
  }
  function seek() {
    var t = requested(), animator = viewer.animator;
    if (t !== null && isFinite(t) && animator.actions.length > 0) {
      t = Math.max(0, Math.min(animator.duration, t));
      animator.pause();
      animator.seek(t);
      animator.display_progress(t);
    }
    viewer.render();
  }
  function loaded() {
    window.addEventListener("hashchange", seek);
    seek();
    document.documentElement.setAttribute("data-opfric-loaded", "true");
  }
})();
