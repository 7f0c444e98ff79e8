#!/usr/bin/env python3
"""Independent null simulation of the clustered DeLong test (numpy + scipy; run by hand, tests never call it).

    python3 scripts/clustered_delong_null.py shared|separate CLUSTERS PER_CLUSTER REPLICATES SEED

The design of `roc::delong::tests::null_rates` (docs/statistics.md "Null simulation"): CLUSTERS clusters of
PER_CLUSTER positives and PER_CLUSTER negatives; per detector (a, b) score = cluster effect + N(0, 1) + 1·[positive],
the cluster effect N(0, 1), shared by a cluster's positives and negatives (`shared`) or drawn separately for each
(`separate`); H0 holds by symmetry. Prints the rejection rates at 5 % of: the clustered test with the I/(I−1)
factor and a normal reference (`cr1z`, what ndrisk computes), the same with a t(I−1) reference (`cr1t`), without
the factor (`cr0z`), a cluster jackknife variance (`jk`), and the plain DeLong test (`plain`). numpy's generator,
not the Rust one: the rates agree in distribution, not replicate by replicate.
"""
import numpy as np, sys
from scipy import stats
def comps(pos,neg):
    k=(pos[:,None]>neg[None,:])+0.5*(pos[:,None]==neg[None,:])
    return k.mean(), k.mean(1), k.mean(0), k
def run(shared, G, per, reps, seed):
    rng=np.random.default_rng(seed)
    cl=np.repeat(np.arange(G),per)
    M=N=G*per
    rej={'cr1z':0,'cr1t':0,'jk':0,'plain':0, 'cr0z':0}
    for r in range(reps):
        def eff():
            p=rng.standard_normal(G); n=p.copy() if shared else rng.standard_normal(G); return p,n
        (uap,uan),(ubp,ubn)=eff(),eff()
        ap=uap[cl]+rng.standard_normal(M)+1; an=uan[cl]+rng.standard_normal(N)
        bp=ubp[cl]+rng.standard_normal(M)+1; bn=ubn[cl]+rng.standard_normal(N)
        A,a10,a01,ka=comps(ap,an); B,b10,b01,kb=comps(bp,bn)
        ua=np.bincount(cl,(a10-A)/M,G)+np.bincount(cl,(a01-A)/N,G)
        ub=np.bincount(cl,(b10-B)/M,G)+np.bincount(cl,(b01-B)/N,G)
        d=ua-ub; v0=(d*d).sum(); v1=v0*G/(G-1)
        diff=A-B
        z=diff/np.sqrt(v1)
        rej['cr1z']+= 2*stats.norm.sf(abs(z))<0.05
        rej['cr1t']+= 2*stats.t.sf(abs(z),G-1)<0.05
        rej['cr0z']+= 2*stats.norm.sf(abs(diff/np.sqrt(v0)))<0.05
        # jackknife over clusters
        dk=ka-kb
        jk=[]
        for g in range(G):
            mp=cl!=g
            jk.append(dk[np.ix_(mp,mp)].mean())
        jk=np.array(jk); vj=(G-1)/G*((jk-jk.mean())**2).sum()
        rej['jk']+= 2*stats.norm.sf(abs(diff/np.sqrt(vj)))<0.05
        # plain delong
        s10=np.cov(np.vstack([a10,b10])); s01=np.cov(np.vstack([a01,b01]))
        vp=(s10[0,0]+s10[1,1]-2*s10[0,1])/M+(s01[0,0]+s01[1,1]-2*s01[0,1])/N
        rej['plain']+= 2*stats.norm.sf(abs(diff/np.sqrt(vp)))<0.05
    return {k:v/reps for k,v in rej.items()}
shared=sys.argv[1]=='shared'; G=int(sys.argv[2]); per=int(sys.argv[3]); reps=int(sys.argv[4]); seed=int(sys.argv[5])
print(sys.argv[1:], run(shared,G,per,reps,seed), flush=True)
