"""The operator interface in the browser (viser): hmi.server builds the page (serve_loop opens it on a running
loop), hmi.security and hmi.viser_gate decide who may open it, hmi.live runs a robot + hand + loop + recorder
behind it. The package itself imports nothing: `palmpick.hmi.server` is imported where it is used."""
