// The person's screen page: shows each prompt the app pushes on /events (Server-Sent Events).
"use strict";
(function () {
  const icon = document.getElementById("icon");
  const step = document.getElementById("step");
  const text = document.getElementById("text");
  const status = document.getElementById("status");
  const button = document.getElementById("fullscreen");
  let icons = {};
  let current = { text: "", action: null, step_words: "", seq: -1 };

  // The largest letters at which the words fit their box (the box is most of the window).
  function fitText() {
    const box = text.parentElement;
    let lo = 16, hi = Math.max(24, Math.floor(window.innerHeight * 0.22));
    text.style.fontSize = hi + "px";
    while (lo < hi) {
      const mid = Math.ceil((lo + hi) / 2);
      text.style.fontSize = mid + "px";
      const used = text.offsetHeight + (step.textContent ? step.offsetHeight * 1.5 : 0);
      const fits = text.scrollWidth <= text.clientWidth && used <= box.clientHeight;
      if (fits) lo = mid; else hi = mid - 1;
    }
    text.style.fontSize = lo + "px";
  }

  function drawIcon(action) {
    const polys = action && icons[action];
    icon.classList.toggle("shown", Boolean(polys));
    if (!polys) { icon.innerHTML = ""; return; }
    const shapes = polys.map(p => '<polygon points="' + p.map(xy => xy.join(",")).join(" ") + '"/>');
    icon.innerHTML = '<svg viewBox="0 0 100 100" role="img" aria-label="' + action + '">' + shapes.join("") + "</svg>";
  }

  function show(state) {
    if (state.seq === current.seq && state.text === current.text) return;
    current = state;
    text.textContent = state.text.replace(/(\d) (cm|m|mm|degrees)\b/g, "$1\u00a0$2");  // "30 cm" on one line
    step.textContent = state.step_words || "";
    drawIcon(state.action);
    document.body.dataset.seq = state.seq;
    document.body.dataset.shownAt = String(Date.now());
    fitText();
  }

  function connect() {
    const events = new EventSource("/events");
    let lostSince = null;
    events.onmessage = e => { status.textContent = ""; lostSince = null; show(JSON.parse(e.data)); };
    events.onerror = () => {
      // Keep the last prompt on screen; say quietly that it may be stale (the browser reconnects).
      lostSince = lostSince || Date.now();
      setTimeout(() => { if (lostSince && Date.now() - lostSince >= 2000) status.textContent = "Reconnecting to the robot\u2026"; }, 2100);
    };
  }

  // The icon takes its share of the width: the words are fitted again when it arrives.
  fetch("/icons/arrows.json").then(r => r.json()).then(j => { icons = j; drawIcon(current.action); fitText(); })
    .catch(() => { icons = {}; });
  if (new URLSearchParams(location.search).has("kiosk")) document.body.classList.add("kiosk");
  button.addEventListener("click", () => document.documentElement.requestFullscreen().catch(() => {}));
  document.addEventListener("fullscreenchange", () => { button.style.display = document.fullscreenElement ? "none" : ""; });
  document.addEventListener("dblclick", () => {
    if (document.fullscreenElement) document.exitFullscreen(); else document.documentElement.requestFullscreen().catch(() => {});
  });
  window.addEventListener("resize", fitText);
  document.fonts.addEventListener("loadingdone", fitText);  // letters change size once the font is in
  document.fonts.ready.then(fitText);
  // Connect once the letters are in (their size decides the fit), or after 1.5 s without them.
  Promise.race([document.fonts.load('bold 64px "Screen"'), new Promise(r => setTimeout(r, 1500))]).then(connect);
})();
