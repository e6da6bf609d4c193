within WMR.Components;
model IdealGear "Gear with constant ratio and constant efficiency, no inertia"
  import SI = WMR.Units;
  parameter SI.TransmissionRatio ratio = 1 "Transmission ratio flange_a.w/flange_b.w";
  parameter SI.Efficiency eta = 1 "Efficiency of the power transmission from flange_a to flange_b";
  WMR.Interfaces.Flange flange_a "Driving (motor-side) flange";
  WMR.Interfaces.Flange flange_b "Driven (load-side) flange";
equation
  flange_a.w = ratio*flange_b.w;
  flange_b.tau = -eta*ratio*flange_a.tau;
  annotation(Documentation(info="<html><p><code>flange_a.w = ratio*flange_b.w</code>,
<code>flange_b.tau = -eta*ratio*flange_a.tau</code>: the power delivered at
<code>flange_b</code> is <code>eta</code> times the power entering at <code>flange_a</code>.
The efficiency is applied in both directions of power flow (no switching on the sign of the
power, which would need events); for <code>eta &lt; 1</code> a back-driven gear is therefore
modelled as lossy in the same proportion. The gear has no inertia: rotating inertias are
reflected into the body (see <code>DiffDriveBody</code>).</p></html>"));
end IdealGear;
