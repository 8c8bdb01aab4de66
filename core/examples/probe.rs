use craneplan::kinematics::{self, hanging_equilibrium};
use craneplan::model::{ActuatedVector, Data, Model, assemble};
fn main() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let mut worst = (0.0f64, 0.0f64);
    for k in 0..72 {
        let q7 = k as f64 * 5f64.to_radians();
        let qa = ActuatedVector::from_column_slice(&[0.0, 0.5, 0.6, 1.0, q7]);
        let eq = hanging_equilibrium(&model, &qa);
        let d5 = (eq.q5 - (std::f64::consts::FRAC_PI_2 - 1.1)).to_degrees();
        let d6 = (eq.q6 - std::f64::consts::FRAC_PI_2).to_degrees();
        worst.0 = worst.0.max(d5.abs());
        worst.1 = worst.1.max(d6.abs());
        if k % 9 == 0 {
            println!(
                "q7 {:.0} deg: dq5 {d5:.3} deg dq6 {d6:.3} deg  iters {}",
                q7.to_degrees(),
                eq.iterations
            );
        }
    }
    println!("worst {worst:?}");
    let q = model.start_configuration();
    let f = kinematics::dh_frames(&model, &mut data, &q);
    for (k, fr) in f.iter().enumerate() {
        println!("K{k}: {:.3?}", fr.trans.as_slice());
    }
    for b in &model.bodies {
        println!("{} {} m={:.2} com={:.3?}", b.name, b.joint_name, b.inertia.mass, b.inertia.com.as_slice());
    }
}
