"""Figures and rendering: matplotlib figures of gaits, replays and studies, and MuJoCo off-screen frames,
stills and videos (EGL)."""
